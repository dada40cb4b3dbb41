"""`dexgrasp sim ...`: generate emulator scenes, look at them, and set them up on a running emulated robot."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any, Callable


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


def load_set_up(robot, capture_background: Callable[[], Any] | None, scene, seed: int):
    """Loads `scene` as a person sets up a real workcell: the table cleared first (the scene's table and light,
    no objects) and pictured for the planner through `capture_background` (the orchestrator's), then the
    objects placed. Returns the robot's `LoadSceneResult` of the full scene. None: the objects only."""
    from sim_robot.scene import scenes_to_data

    if capture_background is not None:
        robot.load_scene(json.dumps(scenes_to_data([scene.cleared()])[0]), seed=seed)
        capture_background()
    return robot.load_scene(json.dumps(scenes_to_data([scene])[0]), seed=seed)


def _load(args: argparse.Namespace) -> int:
    from dexgrasp_client.errors import InvalidArgument
    from dexgrasp_client.orchestrator import OrchestratorClient
    from dexgrasp_client.robot import RobotClient
    from sim_robot.scene import load_scenes
    from sim_robot.splits import generate

    from .stack import service_addresses

    if args.scene:
        scenes = load_scenes(args.scene)
        if len(scenes) != 1:
            raise InvalidArgument(f"{args.scene}: holds {len(scenes)} scenes; give a file of one")
        scene = scenes[0]
    else:
        scene = generate(args.split, args.index + 1, args.seed)[args.index]
    addresses = service_addresses(["robot", "orchestrator"])
    robot = RobotClient(f"grpc://{args.robot or addresses['robot'][0]}")
    orchestrator = None if args.no_background else OrchestratorClient(
        f"grpc://{args.orchestrator or addresses['orchestrator'][0]}")
    try:
        loaded = load_set_up(robot, orchestrator and orchestrator.capture_background, scene, args.seed)
    finally:
        robot.close()
        if orchestrator:
            orchestrator.close()
    print(f"scene {loaded.scene_id}: {', '.join(loaded.object_names)}; "
          + ("no picture of the empty table" if args.no_background else "the empty table pictured for the planner"))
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

    p = sim.add_parser("load", help="set a scene up on the running emulated robot: the cleared table pictured for "
                                    "the planner (through the orchestrator), then the objects placed")
    p.add_argument("--scene", default="", help="scene file of one scene (default: one of --split)")
    p.add_argument("--split", default="unseen-objects", choices=list(SPLITS))
    p.add_argument("--index", type=int, default=0, help="which scene of the split")
    p.add_argument("--seed", type=int, default=0, help="the split's seed, and the emulator's")
    p.add_argument("--no-background", action="store_true", help="place the objects without picturing the table")
    p.add_argument("--robot", default="", help="robot host:port (default: from its settings, as `up` starts it)")
    p.add_argument("--orchestrator", default="", help="orchestrator host:port (default: from its settings)")
    p.set_defaults(func=_load)
