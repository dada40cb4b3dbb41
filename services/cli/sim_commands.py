"""`dexgrasp sim ...`: look at and generate emulator scenes."""

from __future__ import annotations

import argparse
from pathlib import Path


def _scenes(args: argparse.Namespace) -> int:
    from sim_robot.scene import save_scenes
    from sim_robot.splits import generate

    scenes = generate(args.split, args.count, args.seed)
    save_scenes(scenes, args.out)
    print(f"wrote {len(scenes)} {args.split} scenes (seed {args.seed}) to {args.out}")
    return 0


def _render(args: argparse.Namespace) -> int:
    from PIL import Image

    from sim_robot.emulator import Emulator
    from sim_robot.scene import load_scenes

    scenes = load_scenes(args.scene)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for scene in scenes[: args.limit]:
        with Emulator(scene) as emu:
            for camera in ("head", "wrist"):
                path = out / f"{scene.id}_{camera}.png"
                Image.fromarray(emu.render(camera)).save(path)
                print(path)
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    from sim_robot.splits import SPLITS

    sim = sub.add_parser("sim", help="emulator scenes").add_subparsers(dest="sim_command", required=True)

    p = sim.add_parser("scenes", help="generate a seeded set of scenes of a split")
    p.add_argument("--split", required=True, choices=list(SPLITS))
    p.add_argument("--count", type=int, default=10)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True, help="scene file to write (.json or .yaml)")
    p.set_defaults(func=_scenes)

    p = sim.add_parser("render", help="render the head and wrist views of a scene file to PNGs")
    p.add_argument("scene", help="scene file (one scene or a list)")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--limit", type=int, default=10, help="render at most this many scenes of the file")
    p.set_defaults(func=_render)
