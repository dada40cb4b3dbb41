"""How fast does the controller learn? Variants trained for the same wall-clock budget, open-loop error.

    python benchmarks/controller_learning_speed.py --data runs/data/train_v2_noise02_320x240 \
        --cache-dir runs/controller_cpu_noise/feature_cache [--seconds 300 --variants old,now --threads 1]

Each variant trains the `cpu` preset from scratch (cached frozen features, the training loop's own loss,
batches and EMA) for `--seconds`, and every `--report-every` seconds prints the mean error in rad of the first
`execute_steps` actions of chunks sampled with the preset's DDIM steps, on 192 steps of held-out episodes (and of
training episodes), next to holding the current state. Variants run one after another; to compare two on equal terms,
give each the same threads (or run two instances side by side with one thread each, as docs/controller.md did).
"""

from __future__ import annotations

import argparse
import copy
import time
from dataclasses import dataclass, field

import numpy as np
import torch
from transformers import get_cosine_schedule_with_warmup

from services.controller.data import LowDim, open_dataset, split_episodes
from services.controller.diffusion import make_scheduler, sample
from services.controller.feature_cache import FeatureCache
from services.controller.normalizer import Normalizer, Range
from services.controller.policy import build_model
from services.controller.presets import preset
from services.controller.training import EMA, BatchSource, diffusion_loss
from services.features.encoders import build_encoder


@dataclass(frozen=True)
class Variant:
    overrides: dict = field(default_factory=dict)
    lr: float = 2e-3
    batch: int = 64
    per_joint_ranges: bool = False  # one normalisation range per joint instead of per (chunk step, joint)


VARIANTS = {
    "old": Variant({"attn_dropout": 0.1, "summary_token": False}, lr=3e-4, batch=32, per_joint_ranges=True),
    "no-dropout": Variant({"summary_token": False}, lr=1e-3, per_joint_ranges=True),
    "summary": Variant(per_joint_ranges=True),
    "per-step": Variant({"summary_token": False}, lr=1e-3),
    "now": Variant(),
}


def per_joint(normalizer: Normalizer) -> Normalizer:
    a = normalizer.action
    return Normalizer(Range(a.low.min(0), a.high.max(0)), normalizer.state, normalizer.action_frame)


def run(name: str, variant: Variant, args: argparse.Namespace) -> None:
    torch.manual_seed(0)
    config = preset("cpu", **variant.overrides)
    dataset = open_dataset(args.data)
    train_eps, val_eps = split_episodes(len(dataset), 0.05, args.seed)
    low = LowDim.load(dataset, train_eps)
    model = build_model(config)
    normalizer = low.fit_normalizer(config.horizon, config.action_frame)
    if variant.per_joint_ranges:
        normalizer = per_joint(normalizer)
    encoder = build_encoder(model.head_spec.encoder_id, input_size=model.head_spec.input_size)
    cache = FeatureCache(args.cache_dir, dataset, {"head": encoder, "wrist": encoder}, variants=2, seed=args.seed)
    cache.build(train_eps + val_eps, progress=False)
    sources = {"val": BatchSource(model, val_eps, LowDim.load(dataset, val_eps), cache),
               "train": BatchSource(model, train_eps, low, cache)}
    probes = {k: s.draw(np.random.default_rng(5), 192, False) for k, s in sources.items()}
    scheduler = make_scheduler(config)
    optimizer = torch.optim.AdamW(model.parameters(), lr=variant.lr, weight_decay=1e-4, betas=(0.95, 0.999))
    lr_schedule = get_cosine_schedule_with_warmup(optimizer, 100, args.schedule_steps)
    ema = EMA(model, 0.995)
    k = config.execute_steps

    @torch.inference_mode()
    def error(weights: dict) -> dict[str, float]:
        m = copy.deepcopy(model).eval()
        m.load_state_dict(weights)
        out = {}
        for split, b in probes.items():
            obs = m.observation(b["head"], b["wrist"], b["mask"], normalizer.state.normalise(b["state"]))
            noise = torch.randn(len(obs), config.horizon, config.action_dim, generator=torch.Generator().manual_seed(1))
            chunk = normalizer.decode_actions(sample(m.dit, obs, scheduler, noise, config.inference_steps), b["state"])
            out[split] = round((chunk[:, :k] - b["actions"][:, :k]).abs().mean().item(), 4)
        return out

    hold = (probes["val"]["actions"][:, :k] - probes["val"]["state"][:, None]).abs().mean().item()
    print(f"{name}: {variant} (holding still: {hold:.3f} rad)", flush=True)
    rng, generator = np.random.default_rng(0), torch.Generator().manual_seed(0)
    t0, step, report = time.perf_counter(), 0, args.report_every
    while (elapsed := time.perf_counter() - t0) < args.seconds:
        loss = diffusion_loss(model, sources["train"].draw(rng, variant.batch, True), normalizer, scheduler,
                              generator, True, torch.device("cpu"))
        optimizer.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), 1.0)
        optimizer.step()
        lr_schedule.step()
        ema.update(model)
        step += 1
        if elapsed >= report or time.perf_counter() - t0 >= args.seconds:
            report += args.report_every
            print(f"  {elapsed:5.0f} s, step {step}: first {k} actions, EMA weights {error(ema.shadow)}", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", required=True)
    ap.add_argument("--cache-dir", required=True, help="feature cache (built there if missing)")
    ap.add_argument("--variants", default="old,now", help=f"comma-separated, of {sorted(VARIANTS)}")
    ap.add_argument("--seconds", type=float, default=300)
    ap.add_argument("--report-every", type=float, default=60)
    ap.add_argument("--schedule-steps", type=int, default=2000, help="length of the cosine learning-rate schedule")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--seed", type=int, default=42)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    for name in args.variants.split(","):
        if name not in VARIANTS:
            raise SystemExit(f"unknown variant {name!r}; known: {sorted(VARIANTS)}")
        run(name, VARIANTS[name], args)


if __name__ == "__main__":
    main()
