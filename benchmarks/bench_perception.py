"""Perception latency on this CPU at 640×480: `segment` from a ground-truth box and tracking `step`, medians.

    python benchmarks/bench_perception.py [--scenes 10] [--segmenter classical] [--tracker classical]

Frames are the emulator's head view (cluttered train scenes; a recorded grasp episode for `step`), so the
object sizes are the ones the service sees. Prints p50 and p90 in milliseconds of the core call, in-process.
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402


def main() -> None:
    from services.perception import evaluation, service
    from services.perception.masks import mask_box
    from sim_robot.splits import generate

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenes", type=int, default=10)
    parser.add_argument("--episodes", type=int, default=2)
    parser.add_argument("--segmenter", default="classical")
    parser.add_argument("--tracker", default="classical")
    args = parser.parse_args()
    core = service.build_core(service.Settings(segmenter=args.segmenter, tracker=args.tracker))
    scenes = generate("train", max(args.scenes, args.episodes), seed=0)
    segment_ms = []
    for item in evaluation.segmentation_items(scenes[: args.scenes], (640, 480)):
        start = time.perf_counter()
        core.segment(item.image, mask_box(item.mask))
        segment_ms.append((time.perf_counter() - start) * 1e3)
    step_ms = []
    for k, scene in enumerate(scenes[: args.episodes]):
        episode = evaluation.record_episode(scene, k, camera_size=(640, 480))
        session = core.start(episode.frames[0], box=mask_box(episode.masks[0]))
        for frame in episode.frames[1:]:
            start = time.perf_counter()
            core.step(session.session_id, frame)
            step_ms.append((time.perf_counter() - start) * 1e3)
        core.stop(session.session_id)
    for name, values in (("segment", segment_ms), ("step", step_ms)):
        print(f"{name:8s} 640x480 n={len(values):4d}  p50 {np.median(values):6.1f} ms  p90 "
              f"{np.percentile(values, 90):6.1f} ms")


if __name__ == "__main__":
    main()
