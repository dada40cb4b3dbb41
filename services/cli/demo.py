"""`dexgrasp demo`: the whole stack grasping in the emulator on the offline defaults, every part its own process.

The robot driver (MuJoCo emulator), planner (embedded), perception (classical), controller (the shipped
checkpoint) and orchestrator start as services on loopback, as `dexgrasp up` starts them. The demo sets up the
workcell as a person would: the scene's table cleared and pictured for the planner (the orchestrator's
`POST /v1/background`), then an unseen-objects clutter scene placed on it. It POSTs a prompt to the orchestrator's HTTP API and prints the
task's events as they stream back (Server-Sent Events), while it records the head camera. Afterwards it reads
the emulator's ground truth, so the summary says whether the target really was carried out of the workspace — the
check the planner's own verification cannot make. The output directory gets `head.mp4`, `events.jsonl` and
`summary.json`; the exit code is 0 when the task succeeded and the target was carried out of the workspace.
"""

from __future__ import annotations

import argparse
import json
import threading
import time
from pathlib import Path

import numpy as np

FRAME_PERIOD_S = 0.2  # the video's sampling of the head camera (wall clock)


def _write_video(frames: list[np.ndarray], path: Path, fps: float) -> None:
    import cv2

    h, w = frames[0].shape[:2]
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, (w, h))
    for frame in frames:
        writer.write(cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))  # OpenCV writes BGR; our frames are RGB
    writer.release()


def _record(robot, frames: list[np.ndarray], stop: threading.Event) -> None:
    while not stop.wait(FRAME_PERIOD_S):
        try:
            frames.append(robot.observe().head)
        except Exception:  # a frame missed is a frame missed; the task's outcome is read separately
            pass


def default_prompt(scene) -> str:
    target = next(o for o in scene.objects if o.name == scene.target)
    return f"grasp the {target.color_name} {target.category.replace('_', ' ')}"


def run_demo(args: argparse.Namespace) -> int:
    import httpx

    from dexgrasp_client.robot import RobotClient
    from sim_robot.scene import carried_off
    from sim_robot.splits import generate

    from .sim_commands import load_set_up
    from .stack import Stack

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    scene = generate(args.split, args.index + 1, args.seed)[args.index]
    prompt = args.prompt or default_prompt(scene)
    env = {"DEXGRASP_ROBOT_CLOCK": "realtime" if args.realtime else "lockstep"}
    for name in ("robot", "planner", "perception", "features", "controller", "orchestrator"):
        env[f"DEXGRASP_{name.upper()}_LOG_LEVEL"] = "WARNING"
    stack = Stack(["robot", "planner", "perception", "controller", "orchestrator"], env=env)
    print(f"starting robot, planner, perception, controller and orchestrator ({env['DEXGRASP_ROBOT_CLOCK']} "
          "clock) ...", flush=True)
    t0 = time.monotonic()
    stack.start()
    addresses = {child.name: child for child in stack.children}
    robot = RobotClient(f"grpc://{addresses['robot'].address}")
    frames: list[np.ndarray] = []
    stop = threading.Event()
    recorder = threading.Thread(target=_record, args=(robot, frames, stop), daemon=True)
    try:
        base = f"http://127.0.0.1:{addresses['orchestrator'].http_port}"
        with httpx.Client(base_url=base, timeout=httpx.Timeout(30.0, read=None)) as http, \
                open(out / "events.jsonl", "w") as log:
            capture = None if args.no_background else (lambda: http.post("/v1/background").raise_for_status())
            loaded = load_set_up(robot, capture, scene, args.seed)
            start = robot.ground_truth().object(scene.target).position
            print(f"stack up in {time.monotonic() - t0:.0f} s; scene {loaded.scene_id}: {len(loaded.object_names)} "
                  f"objects; prompt {prompt!r}", flush=True)
            frames.append(loaded.observation.head)
            recorder.start()
            reply = http.post("/v1/tasks", json={"prompt": prompt, "max_grasps": args.max_grasps})
            reply.raise_for_status()
            task_id = reply.json()["task_id"]
            with http.stream("GET", f"/v1/tasks/{task_id}/events") as stream:
                for line in stream.iter_lines():
                    if not line.startswith("data: "):
                        continue
                    event = json.loads(line[len("data: "):])
                    log.write(json.dumps(event) + "\n")
                    print(f"  [{event['sequence']:3d}] {event['kind']:<12} {event['message']}", flush=True)
            task = http.get(f"/v1/tasks/{task_id}").json()
        stop.set()
        recorder.join()
        truth = robot.ground_truth().object(scene.target)
        moved = float(np.linalg.norm(truth.position - start))
        removed = carried_off(truth.position, truth.left_table)
        _write_video(frames, out / "head.mp4", fps=1.0 / FRAME_PERIOD_S)
        summary = {"scene": loaded.scene_id, "split": args.split, "prompt": prompt, "target": scene.target,
                   "task": task, "target_start": start.tolist(), "target_end": truth.position.tolist(),
                   "target_moved_m": round(moved, 3), "target_removed": removed,
                   "wall_time_s": round(time.monotonic() - t0, 1)}
        (out / "summary.json").write_text(json.dumps(summary, indent=2))
        print(f"task {task['status']} after {task['attempts']} attempt(s); the emulator's ground truth: the target "
              f"moved {moved:.2f} m. Wrote {out}/head.mp4, events.jsonl, summary.json")
        return 0 if task["status"] == "succeeded" and removed else 1
    finally:
        stop.set()
        robot.close()
        stack.stop()


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="the whole stack grasping in the emulator: prompt in, events and video out")
    p.add_argument("--split", default="unseen-objects")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--index", type=int, default=2, help="which scene of the split (2: a red cup among six others)")
    p.add_argument("--prompt", default="", help="default: 'grasp the <colour> <category>' of the scene's target")
    p.add_argument("--max-grasps", type=int, default=2, help="grasps the task may take before it gives up")
    p.add_argument("--realtime", action="store_true", help="run the emulator at 20 Hz wall clock")
    p.add_argument("--no-background", action="store_true",
                   help="give the planner no picture of the empty table (it estimates the table per image)")
    p.add_argument("--out", default="runs/demo")
    p.set_defaults(func=run_demo)
