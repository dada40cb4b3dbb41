"""`dexgrasp demo`: the stack's robot driver grasping an unseen object in the emulator, end to end over gRPC.

Until the planner, perception and controller services land, the policy is the scripted expert: it plans on
a private copy of the scene (same scene, same seed; lockstep physics is deterministic) and the demo streams
its actions to the robot service in receding-horizon chunks of 6, exactly as a controller client would,
records the head camera to an MP4, checks the grasp against the emulator's ground truth and places the
object. The output directory gets `head.mp4` and `summary.json`.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

CHUNK = 6  # actions executed per chunk, the paper's receding horizon


def _write_video(frames: list[np.ndarray], path: Path, fps: float) -> None:
    import cv2

    h, w = frames[0].shape[:2]
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, (w, h))
    for frame in frames:
        writer.write(cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))  # OpenCV writes BGR; our frames are RGB
    writer.release()


def run_demo(args: argparse.Namespace) -> int:
    from dexgrasp_client.robot import RobotClient
    from sim_robot.emulator import Emulator
    from sim_robot.expert import run_episode
    from sim_robot.scene import scenes_to_data
    from sim_robot.splits import generate
    from sim_robot.success import LIFT_HEIGHT

    from .stack import Stack

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    scene = generate(args.split, args.index + 1, args.seed)[args.index]
    env = {"DEXGRASP_ROBOT_CLOCK": "realtime" if args.realtime else "lockstep", "DEXGRASP_ROBOT_LOG_LEVEL": "WARNING"}
    stack = Stack(["robot"], env=env)
    print(f"starting the robot service ({env['DEXGRASP_ROBOT_CLOCK']} clock) ...", flush=True)
    stack.start()
    robot = RobotClient(f"grpc://{stack.children[0].address}")
    try:
        loaded = robot.load_scene(json.dumps(scenes_to_data([scene])[0]), seed=args.seed)
        print(f"scene {loaded.scene_id}: {len(loaded.object_names)} objects, target {scene.target!r}")
        with Emulator(scene, seed=args.seed) as shadow:  # the expert's private copy, for planning only
            plan = run_episode(shadow, scene.target, seed=args.seed, hold_seconds=0.0)
        lease = robot.acquire_control("dexgrasp-demo")
        frames, t0 = [loaded.observation.head], time.monotonic()
        for start in range(0, len(plan.actions), CHUNK):
            result = robot.execute_chunk(lease.lease_id, plan.actions[start:start + CHUNK], return_observation=True)
            frames.append(result.observation.head)
        truth = robot.ground_truth().object(scene.target)
        grasped = truth.in_hand and truth.height_above_table >= LIFT_HEIGHT
        print(f"grasp {'succeeded' if grasped else 'failed'}: target {truth.height_above_table * 100:.1f} cm above "
              f"the table, in hand: {truth.in_hand} ({len(plan.actions)} steps in {time.monotonic() - t0:.1f} s)")
        if grasped:
            frames.append(robot.place(lease.lease_id).head)
        robot.release_control(lease.lease_id)
        _write_video(frames, out / "head.mp4", fps=20.0 / CHUNK)
        summary = {"scene": loaded.scene_id, "split": args.split, "target": scene.target, "grasped": grasped,
                   "height_above_table_m": truth.height_above_table, "steps": len(plan.actions),
                   "grasp_kind": plan.grasp_kind}
        (out / "summary.json").write_text(json.dumps(summary, indent=2))
        print(f"wrote {out / 'head.mp4'} and {out / 'summary.json'}")
        return 0 if grasped else 1
    finally:
        robot.close()
        stack.stop()


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="the robot service grasping an unseen object in the emulator, over gRPC")
    p.add_argument("--split", default="unseen-objects")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--index", type=int, default=0, help="which scene of the split")
    p.add_argument("--realtime", action="store_true", help="run the emulator at 20 Hz wall clock")
    p.add_argument("--out", default="runs/demo")
    p.set_defaults(func=run_demo)
