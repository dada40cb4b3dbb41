"""`dexgrasp collect ...` and `dexgrasp eval grasp ...`: record demonstrations, evaluate grasp policies."""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

from dexgrasp_client.errors import InvalidArgument


def _collect(args: argparse.Namespace) -> int:
    from sim_robot.dataset import DatasetError
    from sim_robot.recorder import collect, parse_resolution

    try:
        resolution = parse_resolution(args.resolution)
        takeover = _takeover(args.takeover, args.takeover_steps, resolution, args.workers) if args.takeover else None
        report = collect(args.out, args.episodes, split=args.split, seed=args.seed, workers=args.workers,
                         resolution=resolution, progress=not args.quiet,
                         execution_noise=args.execution_noise, table_masks=args.table_masks,
                         lookahead=not args.no_lookahead, grasp_offsets=args.grasp_offsets,
                         noise_phases=tuple(args.noise_phases.split(",")), takeover=takeover)
    except (DatasetError, ValueError) as exc:
        # e.g. resuming a dataset recorded with other arguments: a usage error, not a crash.
        raise InvalidArgument(str(exc)) from exc
    print(f"{report.path}: {report.episodes} demonstrations ({report.new_episodes} new, "
          f"{report.new_failures} failed attempts skipped, {report.failures} in all), "
          f"{report.disk_bytes / 1e6:.1f} MB, {report.demos_per_min:.1f} demos/min")
    return 0


def _takeover(checkpoint: str, steps: str, resolution: tuple[int, int], workers: int):
    """The controller at `checkpoint` ("shipped": the service's default) driving the first steps of each attempt."""
    from services.controller.eval_policy import ControllerPolicyFactory
    from sim_robot.recorder import Takeover

    from sim_robot.evaluation import DEFAULT_MAX_STEPS

    alone, recover = steps in ("all", "recover"), steps == "recover"
    try:
        first, last = (DEFAULT_MAX_STEPS,) * 2 if alone else (int(v) for v in steps.split(":"))
    except ValueError:
        raise InvalidArgument(f"--takeover-steps must look like 15:45 or be 'all' or 'recover', got {steps!r}") from None
    # One intra-op thread per recording worker: the workers already use the cores.
    factory = ControllerPolicyFactory(checkpoint="" if checkpoint == "shipped" else checkpoint,
                                      torch_threads=1 if workers > 1 else 0)
    if factory.resolution() != resolution:
        raise InvalidArgument(f"--takeover controller expects {factory.resolution()} frames; record at its "
                              f"resolution (--resolution {factory.resolution()[0]}x{factory.resolution()[1]})")
    return Takeover(policy=factory, name=factory.api().describe().model_id, steps=(first, last), alone=alone,
                    recover=recover)


def _eval_grasp(args: argparse.Namespace) -> int:
    from services.controller.eval_policy import POLICY_NAME, ControllerPolicyFactory
    from sim_robot.evaluation import evaluate_grasp
    from sim_robot.recorder import parse_resolution
    from sim_robot.scene_errors import SceneError

    scenes = None
    policy, resolution = args.policy, parse_resolution(args.resolution) if args.resolution else None
    if args.policy == POLICY_NAME:
        policy = ControllerPolicyFactory(controller=args.controller, checkpoint=args.checkpoint or "",
                                         token=os.environ.get("DEXGRASP_TOKEN", ""), masks=args.masks,
                                         perception=args.perception, execute_steps=args.execute_steps,
                                         noise_scale=args.noise_scale, inference_steps=args.inference_steps)
        resolution = resolution or policy.resolution()
    elif (args.controller != "local" or args.checkpoint or args.masks != "ground-truth" or args.execute_steps
          or args.noise_scale is not None or args.inference_steps is not None):
        raise InvalidArgument("--controller, --checkpoint, --masks, --execute-steps, --noise-scale and "
                              "--inference-steps apply to --policy controller")
    try:
        if args.scenes:
            from sim_robot.scene import load_scenes

            scenes = load_scenes(args.scenes)
        elif args.episodes is None:
            raise InvalidArgument("--episodes is required with --split")
        results = evaluate_grasp(
            policy, split=None if scenes is not None else args.split, scenes=scenes, episodes=args.episodes,
            seed=args.seed, workers=args.workers, attempts=args.attempts, max_steps=args.max_steps,
            hold_seconds=args.hold, resolution=resolution,
        )
    except (SceneError, ValueError, OSError) as exc:
        raise InvalidArgument(str(exc)) from exc
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=1) + "\n")
    agg = results["aggregated"]
    at = ", ".join(f"@{k} {v:.1%} ({_interval(agg['success_at_ci95'][k])})" for k, v in agg["success_at"].items())
    print(f"{args.policy}: {agg['successes']}/{agg['episodes']} episodes succeeded ({at})"
          + "".join(f", mean {k} {v:.3f}" for k, v in agg.get("policy_mean", {}).items()))
    for cond, row in agg["per_condition"].items():
        print(f"  {cond:<28} {_rates_line(row)}")
    if kinds := agg.get("per_expert_grasp"):
        print("by the expert's grasp: " + "; ".join(f"{kind} {_rates_line(row)}" for kind, row in kinds.items()))
    if failed := agg.get("failed_attempts"):
        lifting = agg.get("lifting_attempts")
        print(f"failed attempts: {failed['count']}, palm at {100 * failed['closest_m_p50']:.1f} cm from the target's "
              f"centre at its closest (median; {_beside_above(failed)}"
              + (f", in the lifting attempts {_beside_above(lifting)}" if lifting else "")
              + f"), {failed['touched_target']:.0%} touched it, {failed['fingers_closed']:.0%} closed the fingers")
    if nothing := agg.get("closed_on_nothing"):
        print(f"closed on nothing in {nothing['count']} attempts: opened again in {nothing['reopened']}, "
              f"then lifted the target in {nothing['lifted_after']}")
    print(f"wrote {out}")
    return 0


def _rates_line(row: dict) -> str:
    return f"{row['successes']}/{row['episodes']}  " + ", ".join(f"@{k} {v:.1%}" for k, v in row["success_at"].items())


def _beside_above(medians: dict[str, float]) -> str:
    return f"{100 * medians['beside_m_p50']:.1f} cm beside it, {100 * medians['above_m_p50']:.1f} cm above"


def register(sub: argparse._SubParsersAction) -> None:
    """`dexgrasp collect`."""
    from sim_robot.dataset import DEFAULT_RESOLUTION
    from sim_robot.recorder import DEFAULT_TAKEOVER_STEPS, NOISY_PHASES
    from sim_robot.splits import SPLIT_NAMES

    default_res = f"{DEFAULT_RESOLUTION[0]}x{DEFAULT_RESOLUTION[1]}"
    p = sub.add_parser("collect", help="record scripted-expert demonstrations into a dataset (resumable)")
    p.add_argument("--episodes", type=int, required=True, help="successful demonstrations the dataset should hold")
    p.add_argument("--split", required=True, choices=list(SPLIT_NAMES))
    p.add_argument("--out", required=True, help="dataset directory (created, or resumed when it exists)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=1, help="parallel worker processes")
    p.add_argument("--resolution", default=default_res, help=f"recording size WxH of both cameras ({default_res})")
    p.add_argument("--execution-noise", dest="execution_noise", type=float, default=0.0,
                   help="std [rad] of correlated offsets added to the executed arm targets during transfer and "
                        "approach while the expert's own targets are recorded: demonstrations of recovery "
                        "(sim_robot.recorder.ExecutionNoise; 0: off)")
    p.add_argument("--noise-phases", dest="noise_phases", default=",".join(NOISY_PHASES),
                   help="comma-separated phases of the expert (sim_robot.expert.PHASES) in which the execution "
                        f"noise is drawn ({','.join(NOISY_PHASES)}); it decays over the few steps after them")
    p.add_argument("--table-masks", dest="table_masks", action="store_true",
                   help="also record where each camera sees the table top (head_table, wrist_table), for "
                        "table-cover augmentation in training")
    p.add_argument("--no-lookahead", dest="no_lookahead", action="store_true",
                   help="record the expert's first-choice grasps without trying them in a copy of the world "
                        "first (the grasps of scripted-expert-v2, which recorded the shipped checkpoint's stage 1)")
    p.add_argument("--grasp-offsets", dest="grasp_offsets", type=float, default=0.0,
                   help="share 0..1 of the demonstrations whose grasp is executed 2.5-5 cm beside the object, "
                        "half of them carried into the grasp (the expert, closing on nothing, opens and grasps "
                        "again) and half corrected on the way down (sim_robot.recorder.GraspOffset; 0: off)")
    p.add_argument("--takeover", default="",
                   help="a controller checkpoint directory (or 'shipped') that drives each attempt's first steps "
                        "before the expert takes over from where it left the hand; only the expert's part is "
                        "recorded: corrections from the states the controller reaches (sim_robot.recorder.Takeover)")
    p.add_argument("--takeover-steps", dest="takeover_steps", default="{}:{}".format(*DEFAULT_TAKEOVER_STEPS),
                   help="range FIRST:LAST of the control step at which the expert takes over, drawn per attempt; "
                        "'all': the controller drives whole attempts and those it lifts and holds are recorded "
                        "(its own successes, to fine-tune it on); 'recover': the same, and when its hand closes on "
                        "nothing the expert opens it and grasps again, its part recorded when it holds")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_collect)


def _interval(ci: list[float]) -> str:
    return f"95 % {ci[0]:.0%}–{ci[1]:.0%}"


def _eval_compare(args: argparse.Namespace) -> int:
    from sim_robot.comparison import compare_reports

    try:
        reports = [json.loads(Path(p).read_text()) for p in (args.first, args.second)]
        result = compare_reports(*reports, attempt=args.attempt)
    except (OSError, ValueError, KeyError) as exc:  # KeyError: not a grasp report
        raise InvalidArgument(f"cannot compare {args.first} and {args.second}: {exc!r}") from exc
    n = result["episodes"]
    print(f"{n} episodes in both (success within {args.attempt} attempt(s)"
          + (f"; {result['unpaired']} in one report only, left out" if result["unpaired"] else "") + ")")
    for name, path in (("first", args.first), ("second", args.second)):
        side = result[name]
        print(f"  {path}: {side['successes']}/{n} = {side['rate']:.1%} ({_interval(side['ci95'])})")
    print(f"lifted by the first only {result['only_first']}, by the second only {result['only_second']}: "
          f"p = {result['p_value']:.3f} (McNemar, exact; below 0.05 the two differ)")
    if args.out:
        Path(args.out).write_text(json.dumps(result, indent=1) + "\n")
    return 0


def register_eval(ev: argparse._SubParsersAction) -> None:
    """`dexgrasp eval grasp`; `ev` is the `eval` group's subparsers."""
    from sim_robot.evaluation import DEFAULT_ATTEMPTS, DEFAULT_MAX_STEPS, POLICIES
    from sim_robot.splits import SPLIT_NAMES

    p = ev.add_parser("grasp", help="grasp success under the paper's metric, success@1/@2/@3 per condition")
    from services.controller.eval_policy import MASK_SOURCES  # registers "controller" (no torch until used)

    p.add_argument("--policy", default="expert", choices=sorted(POLICIES))
    p.add_argument("--controller", default="local",
                   help="with --policy controller: 'local' (checkpoint in-process) or grpc://HOST:PORT")
    p.add_argument("--checkpoint", help="with --policy controller and a local controller: checkpoint directory "
                                        "(default: the shipped one)")
    p.add_argument("--masks", default="ground-truth", choices=list(MASK_SOURCES),
                   help="with --policy controller: the target mask from the emulator, or tracked by perception "
                        "(started from the ground-truth box; perception+robot: the tracker is also told where "
                        "the robot's own arm and hand are seen)")
    p.add_argument("--perception", default="local",
                   help="with --masks perception: 'local' (in-process, default backends) or grpc://HOST:PORT")
    p.add_argument("--execute-steps", dest="execute_steps", type=int, default=0,
                   help="with --policy controller: actions executed per chunk before the next prediction "
                        "(0: the checkpoint's receding horizon)")
    p.add_argument("--noise-scale", dest="noise_scale", type=float, default=None,
                   help="with a local controller: scale of DDIM's starting noise, 0..1 (1: the learnt "
                        "distribution; default: the checkpoint's)")
    p.add_argument("--inference-steps", dest="inference_steps", type=int, default=None,
                   help="with a local controller: DDIM steps per chunk (default: the checkpoint's)")
    source = p.add_mutually_exclusive_group(required=True)
    source.add_argument("--split", choices=list(SPLIT_NAMES))
    source.add_argument("--scenes", help="a scene file (.json/.yaml, one scene or a list) instead of a split")
    p.add_argument("--episodes", type=int, help="episodes (required with --split; default: every scene of --scenes)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True, help="results JSON file")
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--attempts", type=int, default=DEFAULT_ATTEMPTS, help="tries per episode (success@1..N)")
    p.add_argument("--max-steps", type=int, default=DEFAULT_MAX_STEPS, help="control steps per attempt")
    p.add_argument("--hold", type=float, default=None, help="hold time in seconds (default: the paper's 20 s)")
    p.add_argument("--resolution", default=None, help="camera size WxH for policies that observe images")
    p.set_defaults(func=_eval_grasp)

    p = ev.add_parser("compare", help="two grasp reports on the same episodes: rates with 95 % intervals and "
                                      "whether they differ (paired, McNemar's exact test)")
    p.add_argument("first", help="a `dexgrasp eval grasp` results JSON")
    p.add_argument("second", help="another, run on the same split, episodes and seed")
    p.add_argument("--attempt", type=int, default=1, help="compare success within this many attempts")
    p.add_argument("--out", help="also write the comparison as JSON")
    p.set_defaults(func=_eval_compare)
