"""`dexgrasp eval planner`: the planner's grounding, proposal, completion and verification accuracy on
emulator scenes, ground truth from the emulator (docs/planner.md has the figures and the commands)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

DEFAULT_PROMPTS = Path(__file__).resolve().parents[2] / "examples" / "prompts" / "long_horizon.json"


def _run(args: argparse.Namespace) -> int:
    from services.planner import evaluation
    from services.planner.core import Planner
    from services.planner.service import Settings, build_backend

    if args.scenes:
        from sim_robot.scene import load_scenes

        scenes = load_scenes(args.scenes)[: args.count or None]
    else:
        from sim_robot.splits import generate

        scenes = generate(args.split, args.count, args.seed)
    tasks = [t.strip() for t in args.tasks.split(",") if t.strip()] or list(evaluation.TASKS)
    unknown = set(tasks) - set(evaluation.TASKS)
    if unknown:
        print(f"unknown tasks {sorted(unknown)}; valid: {', '.join(evaluation.TASKS)}", file=sys.stderr)
        return 2
    settings = Settings(backend=args.backend, grpc_port=0, http_port=0)
    if args.backend == "embedded":
        from services.planner.embedded_backend import EmbeddedBackend
        from services.planner.embedding import Embedder

        embedder = Embedder(settings.embedding_model_dir or None)

        def make_planner(background):
            return Planner(EmbeddedBackend(settings.workspace, background=background, embedder=embedder),
                           settings.workspace)
    else:
        backend = build_backend(settings)

        def make_planner(background):
            return Planner(backend, settings.workspace)

    prompts = evaluation.load_prompts(args.prompts) if "proposal" in tasks else []
    report = evaluation.run(scenes, tasks, make_planner, prompts=prompts,
                            use_background=not args.no_background_image, seed=args.seed,
                            progress=lambda s: print(s, file=sys.stderr) if args.verbose else None)
    report["config"] = {"backend": args.backend, "split": None if args.scenes else args.split,
                        "scenes": args.scenes, "count": len(scenes), "seed": args.seed, "tasks": tasks,
                        "prompts": str(args.prompts) if prompts else None,
                        "background_image": not args.no_background_image}
    text = json.dumps(report, indent=1)
    if args.out:
        Path(args.out).write_text(text)
    print(json.dumps(report["aggregated"], indent=1))
    return 0


def register(eval_subparsers: argparse._SubParsersAction) -> None:
    from sim_robot.splits import SPLIT_NAMES

    p = eval_subparsers.add_parser("planner", help="planner accuracy on emulator scenes (ground truth from the emulator)")
    p.add_argument("--backend", default="embedded", choices=["embedded", "openai"],
                   help="openai reads DEXGRASP_PLANNER_OPENAI_* for the server")
    p.add_argument("--split", default="train", choices=list(SPLIT_NAMES))
    p.add_argument("--count", type=int, default=30, help="number of scenes")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--scenes", help="a scene file (docs/scenes.md) instead of a generated split")
    p.add_argument("--prompts", default=str(DEFAULT_PROMPTS), help="prompt file (examples/prompts/long_horizon.json)")
    p.add_argument("--tasks", default="",
                   help="comma-separated subset (default: all) of grounding, proposal (with completion), "
                        "target_completion (a one-object prompt: at the start, pushed, taken away), verification")
    p.add_argument("--no-background-image", action="store_true",
                   help="embedded: estimate the table from each image instead of an empty-table picture")
    p.add_argument("--out", help="write the full report (per_item, aggregated) here as JSON")
    p.add_argument("-v", "--verbose", action="store_true")
    p.set_defaults(func=_run)

