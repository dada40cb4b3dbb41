"""Success rate of the scripted expert on the real scene library under the paper's 20 s hold metric.

    MUJOCO_GL=egl python benchmarks/expert_success.py --split single-unseen --episodes 200
    MUJOCO_GL=egl python benchmarks/expert_success.py --split single-seen --episodes 200
    MUJOCO_GL=egl python benchmarks/expert_success.py --split unseen-objects --episodes 200
    ... --no-lookahead     the planner's own grasps, not tried first in a copy of the world

Scene i of a split is `splits.generate(split, ...)[i]` (deterministic); the expert's noise seed is i.
`--workers 2` runs episodes in two processes (MuJoCo is single-threaded). `--out FILE` writes every episode's
result (scene, target, size, grasp kind, success, reason) as JSON, to look at the failure classes.
"""

from __future__ import annotations

import argparse
import collections
import json
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from sim_robot.expert import GraspStrategy
from sim_robot.splits import SPLIT_NAMES, generate


def _episode(args: tuple[object, int, float, bool]) -> tuple:
    from sim_robot.emulator import Emulator
    from sim_robot.expert import run_episode

    scene, index, hold, lookahead = args
    em = Emulator(scene)
    res = run_episode(em, scene.target, index, hold_seconds=hold, lookahead=lookahead)
    obj = scene.target_object
    size = np.round(np.array(obj.half_extents) * 2, 3).tolist()
    return (index, res.success, obj.name, obj.category, res.grasp_kind, size, obj.mass, len(scene.objects),
            res.steps, res.reason, str(res.extra.get("strategy", "")))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--split", default="single-unseen", choices=SPLIT_NAMES)
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--first", type=int, default=0, help="first scene index")
    ap.add_argument("--seed", type=int, default=0, help="split seed")
    ap.add_argument("--hold", type=float, default=20.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", help="write per-episode results to this JSON file")
    ap.add_argument("--no-lookahead", action="store_true",
                    help="execute the planner's own grasp without first trying it (and alternatives) in a copy")
    args = ap.parse_args()
    scenes = generate(args.split, args.first + args.episodes, args.seed)
    jobs = [(scenes[i], i, args.hold, not args.no_lookahead) for i in range(args.first, args.first + args.episodes)]
    by_cat: dict[str, list[int]] = collections.defaultdict(lambda: [0, 0])
    ok, steps, per_episode, alternatives = 0, [], [], 0
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        for index, success, name, cat, kind, size, mass, n_obj, n_steps, reason, strategy in pool.map(_episode, jobs):
            per_episode.append({"scene": index, "target": name, "category": cat, "size": size, "mass": mass,
                                "objects": n_obj, "grasp": kind, "steps": n_steps, "success": bool(success),
                                "reason": reason, "strategy": strategy})
            alternatives += strategy != str(GraspStrategy())
            ok += success
            steps.append(n_steps)
            by_cat[cat][0] += success
            by_cat[cat][1] += 1
            if not success:
                print(f"scene {index}: FAIL {name} {size} {mass:.2f} kg, {n_obj} objects, {kind} grasp: {reason}",
                      flush=True)
    dt = time.perf_counter() - t0
    n = len(jobs)
    print(f"{args.split}: success {ok}/{n} = {ok / n:.1%} ({args.hold:.0f} s hold, split seed {args.seed}, "
          f"scenes {args.first}..{args.first + n - 1}), {np.mean(steps):.0f} control steps per grasp, {dt:.0f} s wall; "
          + ("planner's own grasps only" if args.no_lookahead
             else f"look-ahead chose an alternative in {alternatives}"))
    print("  " + ", ".join(f"{c} {s}/{k}" for c, (s, k) in sorted(by_cat.items())))
    if args.out:
        with open(args.out, "w") as f:
            json.dump({"split": args.split, "seed": args.seed, "hold_s": args.hold, "success": ok, "episodes": n,
                       "wall_s": dt, "per_episode": per_episode}, f, indent=1)


if __name__ == "__main__":
    main()
