"""`dexgrasp train`: train the diffusion controller on demonstrations; `dexgrasp import-demos`: bring your own.

    dexgrasp train --preset cpu --data runs/data/train_320x240 --out runs/controller_cpu
    torchrun --nproc_per_node 2 -m services.cli.main train --preset cpu --data DIR --out DIR   # DDP
"""

from __future__ import annotations

import argparse
import dataclasses
import json


def _train(args: argparse.Namespace) -> int:
    from services.controller.training import TrainOptions, train

    fields = {f.name for f in dataclasses.fields(TrainOptions)}
    values = {k: v for k, v in vars(args).items() if k in fields and v is not None}
    values["data"] = values["data"][0] if len(values["data"]) == 1 else tuple(values["data"])
    options = TrainOptions(**values)
    summary = train(options)
    print(json.dumps(summary))
    return 0


def _import(args: argparse.Namespace) -> int:
    from services.controller.importers import import_paper_zarr

    report = import_paper_zarr(args.source, args.out, bgr=args.bgr, split=args.split)
    print(json.dumps(report))
    return 0


def _export(args: argparse.Namespace) -> int:
    from services.controller.training import export

    print(export(args.checkpoint, args.out, ema=not args.raw))
    return 0


def _average(args: argparse.Namespace) -> int:
    from services.controller.training import average

    print(average(args.checkpoints, args.out, args.weights))
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    from services.controller.presets import PRESETS
    from services.controller.training import LOSS_WEIGHTINGS, TrainOptions

    d = TrainOptions(preset="", data="", out="")
    p = sub.add_parser("train", help="train the diffusion controller on a demonstration dataset",
                       description="Train (or resume, when OUT/last exists) the diffusion controller. Multi-process "
                                   "DDP: run under torchrun.")
    p.add_argument("--preset", required=True, choices=sorted(PRESETS))
    p.add_argument("--data", required=True, nargs="+", type=str,
                   help="dataset directory (docs/controller.md); several are trained on as one")
    p.add_argument("--out", required=True, help="run directory: checkpoints last/ and final/, train_log.jsonl")
    p.add_argument("--steps", type=int, default=d.steps, help="optimizer steps in total")
    p.add_argument("--batch-size", dest="batch_size", type=int, default=d.batch_size, help="per process")
    p.add_argument("--lr", type=float, default=d.lr)
    p.add_argument("--weight-decay", dest="weight_decay", type=float, default=d.weight_decay)
    p.add_argument("--warmup-steps", dest="warmup_steps", type=int, default=d.warmup_steps)
    p.add_argument("--grad-clip", dest="grad_clip", type=float, default=d.grad_clip)
    p.add_argument("--ema", dest="ema_decay", type=float, default=d.ema_decay, help="EMA decay (0: off)")
    p.add_argument("--seed", type=int, default=d.seed)
    p.add_argument("--val-fraction", dest="val_fraction", type=float, default=d.val_fraction,
                   help="episodes held out for the validation loss")
    p.add_argument("--val-every", dest="val_every", type=int, default=d.val_every)
    p.add_argument("--val-samples", dest="val_samples", type=int, default=d.val_samples)
    p.add_argument("--checkpoint-every", dest="checkpoint_every", type=int, default=d.checkpoint_every)
    p.add_argument("--precision", choices=["auto", "bf16", "fp32"], default=d.precision)
    p.add_argument("--cache-dir", dest="cache_dir", default=d.cache_dir, help="feature cache (default OUT/feature_cache)")
    p.add_argument("--aug-variants", dest="aug_variants", type=int, default=d.aug_variants,
                   help="cached feature variants per frame: 1 clean + N-1 colour-jittered")
    p.add_argument("--aug-seed", dest="aug_seed", type=int, default=d.aug_seed,
                   help="seed of the cached variants' jitter, covers and lights (default: --seed); runs that "
                        "differ only in --seed share one cache's variants with the same --aug-seed")
    p.add_argument("--no-immiscible", dest="immiscible", action="store_false", default=True)
    p.add_argument("--loss-weighting", dest="loss_weighting", choices=LOSS_WEIGHTINGS, default=d.loss_weighting,
                   help="ε-MSE weight per diffusion step (services.controller.training.timestep_weights)")
    p.add_argument("--loss-weight-cap", dest="loss_weight_cap", type=float, default=d.loss_weight_cap)
    p.add_argument("--device", default=d.device)
    p.add_argument("--threads", type=int, default=d.threads, help="torch threads per process (0: default)")
    p.add_argument("--no-progress", dest="progress", action="store_false", default=True)
    p.add_argument("--stop-after", dest="stop_after", type=int, default=d.stop_after,
                   help="run this many steps now, checkpoint and exit (resume later); 0: to --steps")
    p.add_argument("--init-from", dest="init_from", default=d.init_from,
                   help="start from this checkpoint's weights and normalisation (fine-tuning), e.g. the shipped one")
    p.add_argument("--episodes", type=int, default=d.episodes,
                   help="train on the dataset's first N episodes (0: all), e.g. those an earlier run was trained on")
    p.add_argument("--balance-grasps", dest="balance_grasps", action="store_true", default=d.balance_grasps,
                   help="draw samples so that each grasp kind of the manifest (top, side) gives the same share")
    p.add_argument("--table-covers", dest="table_covers", type=float, default=d.table_covers,
                   help="share of the jittered feature variants that show another table cover, laid on the table "
                        "top recorded by `collect --table-masks` (0: off; services/controller/table_covers.py)")
    p.add_argument("--light-jitter", dest="light_jitter", type=float, default=d.light_jitter,
                   help="share of the jittered feature variants shown under another random light, one per "
                        "episode (0: off; services/controller/augment.py)")
    p.add_argument("--mask-perturbation", dest="mask_perturbation", type=float, default=d.mask_perturbation,
                   help="share of the training samples whose target mask gets a tracker's errors: outline, "
                        "shift, a part under the fingers, a piece of arm (0: off; services/controller/augment.py)")
    p.add_argument("--overrides", default="", help='JSON of preset fields to change, e.g. \'{"horizon": 32}\'')
    p.set_defaults(func=_train)

    p = sub.add_parser("export-controller", help="a shippable checkpoint (weights + config) from a training one")
    p.add_argument("checkpoint", help="a training checkpoint directory, e.g. RUN/last")
    p.add_argument("--out", required=True)
    p.add_argument("--raw", action="store_true", help="the raw weights even when EMA weights are stored")
    p.set_defaults(func=_export)

    p = sub.add_parser("average-controllers", help="a weight-space average of fine-tunes of one checkpoint",
                       description="Average the weights of checkpoints that share one model, config and normaliser "
                                   "(a checkpoint and its fine-tunes): WiSE-FT, model soups.")
    p.add_argument("checkpoints", nargs="+", help="checkpoint directories (two or more)")
    p.add_argument("--weights", nargs="+", type=float, default=None, help="one per checkpoint, summing to 1 "
                   "(default: equal)")
    p.add_argument("--out", required=True)
    p.set_defaults(func=_average)

    p = sub.add_parser("import-demos", help="convert the paper code's zarr demonstrations into a dataset")
    p.add_argument("source", help="zarr store with data/{action,right_state,rgbm,right_cam_img}, meta/episode_ends")
    p.add_argument("--out", required=True, help="dataset directory to write")
    p.add_argument("--bgr", action="store_true", help="the source images are BGR (converted to RGB)")
    p.add_argument("--split", default="imported", help="split name recorded for the episodes")
    p.set_defaults(func=_import)


def main(argv: list[str] | None = None) -> int:
    """`python -m services.cli.train_command train ...` (what `torchrun` launches; same as `dexgrasp train`)."""
    import logging

    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
    parser = argparse.ArgumentParser(prog="python -m services.cli.train_command")
    register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    raise SystemExit(main())
