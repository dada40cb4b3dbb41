"""Emulator speed: physics real-time factor without rendering, and render time per camera.

    MUJOCO_GL=egl python benchmarks/bench_emulator.py [--objects 6] [--seconds 20]

Uses plain timers; figures are medians over many calls on one core (MuJoCo's step is single-threaded).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from sim_robot.emulator import Emulator
from sim_robot.expert import run_episode
from sim_robot.splits import generate
from sim_robot.spec import ROBOT


def _scene(objects: int):
    """The first real-library scene with at least `objects` objects (single-unseen for 1, clutter otherwise)."""
    if objects <= 1:
        return generate("single-unseen", 1)[0]
    return next(s for s in generate("unseen-objects", 50) if len(s.objects) >= objects)


def physics_rtf(objects: int, seconds: float) -> tuple[float, float]:
    """(real-time factor under random joint motion, real-time factor of a scripted grasp + hold)."""
    em = Emulator(_scene(objects))
    rng = np.random.default_rng(0)
    a = np.array(ROBOT.home)
    steps = int(seconds / ROBOT.control_period)
    t0 = time.perf_counter()
    for _ in range(steps):
        a = np.clip(a + rng.uniform(-0.05, 0.05, 13), ROBOT.lower, ROBOT.upper)
        em.step(a)
    random_rtf = em.sim_time / (time.perf_counter() - t0)
    em.reset(0)
    t0 = time.perf_counter()
    run_episode(em, em.object_names[0], 0, hold_seconds=seconds)
    grasp_rtf = em.sim_time / (time.perf_counter() - t0)
    return random_rtf, grasp_rtf


def render_ms(size: tuple[int, int], objects: int, n: int = 60) -> dict[str, float]:
    em = Emulator(_scene(objects), camera_sizes={"head": size, "wrist": size})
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
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--objects", type=int, default=6)
    ap.add_argument("--seconds", type=float, default=20.0)
    args = ap.parse_args()
    random_rtf, grasp_rtf = physics_rtf(args.objects, args.seconds)
    print(f"physics ({args.objects} objects, dt={ROBOT.physics_timestep * 1000:.0f} ms, no rendering): "
          f"{random_rtf:.0f}x real time under random motion, {grasp_rtf:.0f}x during a grasp and hold")
    for size in ((640, 480), (224, 224)):
        for name, ms in render_ms(size, args.objects).items():
            print(f"render {size[0]}x{size[1]} {name}: {ms:.1f} ms (median)")


if __name__ == "__main__":
    main()
