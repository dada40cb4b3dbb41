"""The whole loop on the offline defaults, scene after scene: how often a prompt ends with the target carried away.

Each scene of a split is loaded into an emulated robot (lockstep) — first cleared, so the orchestrator hands the
planner its picture of the empty table, as at a real workcell's set-up (`--no-background`: no picture) — and the prompt "grasp the <colour> <category>"
of its target goes to the orchestrator, which drives the embedded planner, the classical perception and the
shipped controller (all in-process, as `local` dependencies). After the task, the emulator's ground truth says
whether the target really was carried away, so the orchestrator's own verdict — the planner's verification and
completion check — is scored against it. Carried means gone from the workspace: more than 10 cm beyond it or off
the table (`sim_robot.scene.carried_off`), where placing an object leaves it — not merely moved: a knocked bottle
can roll 15 cm and stay within reach. `carried_at[k]`: the target carried with a verified grasp within k attempts
(the system's success@k); `carried_rate` also counts a target carried there without one. Prints the figures and
writes per-task rows.

    MUJOCO_GL=egl python benchmarks/bench_stack.py --split single-unseen --episodes 20 --out stack.json
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from services.cli.demo import default_prompt
from services.cli.sim_commands import load_set_up


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--split", default="single-unseen")
    ap.add_argument("--episodes", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--max-grasps", type=int, default=1, help="grasps per task (1: the prompt names one object)")
    ap.add_argument("--attempts", type=int, default=3, help="attempts per grasp, as the paper's @3")
    ap.add_argument("--no-robot-masks", action="store_true", help="do not tell the tracker where the robot is")
    ap.add_argument("--no-background", action="store_true", help="give the planner no picture of the empty table")
    ap.add_argument("--resolution", default="", help="camera size WxH (default: the robot spec's 640x480)")
    ap.add_argument("--out", default="")
    args = ap.parse_args()

    from services.orchestrator.core import Orchestrator
    from services.orchestrator.loop import LoopSettings, Services
    from services.orchestrator.store import MemoryTaskStore
    from services.registry import resolve
    from sim_robot.recorder import parse_resolution
    from sim_robot.scene import carried_off
    from sim_robot.splits import generate

    size = {}
    if args.resolution:
        w, h = parse_resolution(args.resolution)
        size = dict(head_width=w, head_height=h, wrist_width=w, wrist_height=h)
    robot = resolve("robot", "local", clock="lockstep", scene_split=args.split, scene_seed=args.seed, **size)
    services = Services(resolve("planner", "local"), resolve("perception", "local"),
                        resolve("controller", "local", max_batch=1, max_wait_ms=0.0), robot)
    orchestrator = Orchestrator(services, MemoryTaskStore(), LoopSettings(robot_masks=not args.no_robot_masks),
                                max_attempts_per_grasp=args.attempts, max_grasps=args.max_grasps)
    rows = []
    try:
        for i, scene in enumerate(generate(args.split, args.episodes, args.seed)):
            load_set_up(robot, None if args.no_background else orchestrator.capture_background, scene,
                        args.seed + i)
            before = {o.name: o.position for o in robot.ground_truth().objects}
            t0 = time.perf_counter()
            task = orchestrator.submit(default_prompt(scene))
            events = list(orchestrator.events(task.task_id))
            task = orchestrator.get(task.task_id)
            after = robot.ground_truth().objects
            carried = {o.name for o in after if carried_off(o.position, o.left_table)}
            moved = next(float(np.linalg.norm(o.position - before[o.name])) for o in after if o.name == scene.target)
            attempts = [e for e in events if e.kind == "attempt"]
            rows.append({"scene": scene.id, "target": scene.target, "prompt": task.prompt,
                         "status": task.status.name.lower(), "error": task.error, "attempts": task.attempts,
                         "verified_at": next((a.payload["attempt"] for a in attempts if a.payload["grasped"]), None),
                         "target_moved_m": round(moved, 3), "carried": scene.target in carried,
                         "others_carried": sorted(carried - {scene.target}),
                         "target_rest": [round(float(v), 3) for v in next(o.position for o in after
                                                                          if o.name == scene.target)],
                         "events": [f"{e.kind}: {e.message}" + (f" ({e.payload['reasoning']})"
                                                                 if e.payload.get("reasoning") else "")
                                    for e in events],
                         "control_steps": sum(a.payload["steps"] for a in attempts),
                         "wall_s": round(time.perf_counter() - t0, 2)})
            r = rows[-1]
            print(f"{i:3d} {scene.id:<28} {r['status']:<9} attempts {r['attempts']} carried {r['carried']!s:<5} "
                  f"{r['wall_s']:6.1f} s  {r['prompt']}", flush=True)
    finally:
        orchestrator.close()
        for api in (services.planner, services.perception, services.controller, robot):
            api.close()
    n = len(rows)
    carried = [r for r in rows if r["carried"]]
    succeeded = [r for r in rows if r["status"] == "succeeded"]
    steps = sum(r["control_steps"] for r in rows)
    summary = {
        "split": args.split, "episodes": n, "resolution": args.resolution or "640x480", "seed": args.seed, "attempts_per_grasp": args.attempts,
        "robot_masks": not args.no_robot_masks, "background_picture": not args.no_background,
        "carried_rate": len(carried) / n,
        "carried_at": {str(k): sum(r["carried"] and (r["verified_at"] or 99) <= k for r in rows) / n
                       for k in range(1, args.attempts + 1)},
        "task_succeeded_rate": len(succeeded) / n,
        "agreement": sum((r["status"] == "succeeded") == r["carried"] for r in rows) / n,
        "succeeded_not_carried": sum(r["status"] == "succeeded" and not r["carried"] for r in rows),
        "another_object_carried": sum(bool(r["others_carried"]) for r in rows),
        "carried_not_succeeded": sum(r["carried"] and r["status"] != "succeeded" for r in rows),
        "median_task_wall_s": float(np.median([r["wall_s"] for r in rows])),
        "wall_s_per_control_step": sum(r["wall_s"] for r in rows) / max(1, steps),
    }
    print(json.dumps(summary, indent=2))
    if args.out:
        with open(args.out, "w") as f:
            json.dump({"summary": summary, "per_task": rows}, f, indent=2)


if __name__ == "__main__":
    main()
