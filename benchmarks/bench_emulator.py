"""Emulator speed: physics real-time factor without rendering, and render time per camera.

    MUJOCO_GL=egl python benchmarks/bench_emulator.py [--objects 6] [--seconds 20] [--grasps 5]

Plain timers. Physics is single-threaded, so each real-time factor is given against wall time and against this
process's CPU time (the figure for one core, robust to other jobs sharing the machine). The grasp figure is the
scripted expert's grasp (its IK included) plus the 20-s hold, summed over the first `--grasps` scenes with at
least `--objects` objects, each grasping the scene's target; "replayed" is the same simulation without the expert:
its recorded actions stepped again from the same reset, then the hold — the physics alone, which is what the issue's
target is about. Render times are medians over many calls.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from sim_robot.emulator import Emulator
from sim_robot.expert import run_episode
from sim_robot.splits import generate
from sim_robot.success import hold_test
from sim_robot.spec import ROBOT


def _scenes(objects: int, count: int) -> list:
    """The first real-library scenes with at least `objects` objects (single-unseen for 1, clutter otherwise)."""
    if objects <= 1:
        return generate("single-unseen", count)
    return [s for s in generate("unseen-objects", 20 * count) if len(s.objects) >= objects][:count]


def _timed(fn) -> tuple[float, float]:
    w0, c0 = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - w0, time.process_time() - c0


def physics_rtf(objects: int, seconds: float, grasps: int) -> dict[str, tuple[float, float]]:
    """{"random": (wall RTF, CPU RTF) under random joint motion, "grasp": the same for the expert's grasp + hold,
    "replayed": for its actions replayed (physics only)}."""
    scenes = _scenes(objects, grasps)
    em = Emulator(scenes[0])
    rng = np.random.default_rng(0)
    steps = int(seconds / ROBOT.control_period)

    def random_motion() -> None:
        a = np.array(ROBOT.home)
        for _ in range(steps):
            a = np.clip(a + rng.uniform(-0.05, 0.05, 13), ROBOT.lower, ROBOT.upper)
            em.step(a)

    wall, cpu = _timed(random_motion)
    out = {"random": (em.sim_time / wall, em.sim_time / cpu)}
    totals = {"grasp": [0.0, 0.0, 0.0], "replayed": [0.0, 0.0, 0.0]}  # sim, wall, CPU seconds
    for i, scene in enumerate(scenes):
        em = Emulator(scene, seed=i)
        episode = []
        # The planner's own grasp: the look-ahead's trial in a copy of the world is planning, timed by the
        # collection benchmark, not the emulator's speed.
        w, c = _timed(lambda: episode.append(run_episode(em, scene.target, i, hold_seconds=seconds, lookahead=False)))
        totals["grasp"] = [a + b for a, b in zip(totals["grasp"], (em.sim_time, w, c))]

        def replay() -> None:
            em.reset(i)
            for a in episode[0].actions:
                em.step(a)
            hold_test(em, scene.target, episode[0].actions[-1], seconds=seconds)

        w, c = _timed(replay)
        totals["replayed"] = [a + b for a, b in zip(totals["replayed"], (em.sim_time, w, c))]
    for key, (sim, wall, cpu) in totals.items():
        out[key] = (sim / wall, sim / cpu)
    return out


def render_ms(size: tuple[int, int], objects: int, n: int = 60) -> dict[str, float]:
    em = Emulator(_scenes(objects, 1)[0], camera_sizes={"head": size, "wrist": size})
    out = {}
    for cam in ("head", "wrist"):
        for kind in ("rgb", "depth", "segmentation"):
            em.render(cam, kind)  # warm-up: context creation and texture upload
            times = []
            for _ in range(n):
                t0 = time.perf_counter()
                em.render(cam, kind)
                times.append(time.perf_counter() - t0)
            out[f"{cam}/{kind}"] = 1000 * statistics.median(times)
    em.close()
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--objects", type=int, default=6)
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--grasps", type=int, default=5)
    args = ap.parse_args()
    rtf = physics_rtf(args.objects, args.seconds, args.grasps)
    print(f"physics ({args.objects}+ objects, dt={ROBOT.physics_timestep * 1000:.0f} ms, no rendering), real-time "
          f"factor wall / CPU: {rtf['random'][0]:.0f}x / {rtf['random'][1]:.0f}x under random motion, "
          f"{rtf['grasp'][0]:.0f}x / {rtf['grasp'][1]:.0f}x during {args.grasps} grasps and "
          f"{args.seconds:.0f}-s holds with the expert's IK, {rtf['replayed'][0]:.0f}x / {rtf['replayed'][1]:.0f}x "
          "for the same physics replayed without it")
    for size in ((640, 480), (320, 240), (224, 224)):
        for name, ms in render_ms(size, args.objects).items():
            print(f"render {size[0]}x{size[1]} {name}: {ms:.1f} ms (median)")


if __name__ == "__main__":
    main()
