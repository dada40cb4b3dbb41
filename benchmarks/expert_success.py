"""Success rate of the scripted expert on random primitive scenes under the paper's 20 s hold metric.

    MUJOCO_GL=egl python benchmarks/expert_success.py --episodes 100 --objects 1
    MUJOCO_GL=egl python benchmarks/expert_success.py --episodes 100 --objects 6
"""

from __future__ import annotations

import argparse
import collections
import time

import numpy as np

from sim_robot.emulator import Emulator
from sim_robot.expert import run_episode
from sim_robot.primitive_scenes import PrimitiveBuilder, random_scene


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--objects", type=int, default=1)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--hold", type=float, default=20.0)
    args = ap.parse_args()
    ok = 0
    by_kind: dict[str, list[int]] = collections.defaultdict(lambda: [0, 0])
    t0 = time.perf_counter()
    for seed in range(args.first_seed, args.first_seed + args.episodes):
        scene = random_scene(seed, args.objects)
        em = Emulator(scene, builder=PrimitiveBuilder())
        res = run_episode(em, scene.target, seed, hold_seconds=args.hold)
        ok += res.success
        by_kind[res.grasp_kind][0] += res.success
        by_kind[res.grasp_kind][1] += 1
        if not res.success:
            o = scene.objects[0]
            print(f"seed {seed}: FAIL {o.shape} {np.round(np.array(o.half_extents) * 2, 3).tolist()} "
                  f"{o.mass:.2f} kg {res.grasp_kind}: {res.reason}")
    dt = time.perf_counter() - t0
    print(f"success {ok}/{args.episodes} = {ok / args.episodes:.1%} ({args.objects} objects per scene, "
          f"{args.hold:.0f} s hold), {dt:.0f} s wall")
    for kind, (s, n) in sorted(by_kind.items()):
        print(f"  {kind}: {s}/{n}")


if __name__ == "__main__":
    main()
