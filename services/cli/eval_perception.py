"""`dexgrasp eval perception`: segmentation and tracking against the emulator's ground truth, as JSON.

    dexgrasp eval perception --split unseen-backgrounds --count 300 --seed 0 --out seg.json
    dexgrasp eval perception --split train --count 10 --episodes 10 --disturbed 5 --out track.json
    dexgrasp eval perception --scenes my_scenes.yaml --out mine.json --target grpc://127.0.0.1:50053

The JSON has `per_item` (one row per segmented object and per tracked episode) and `aggregated` (per
condition "background/lighting" and "all": `mean_iou` for segmentation, `track_mean_iou` for tracking).
"""

from __future__ import annotations

import argparse
import json
from itertools import islice
from pathlib import Path


def _run(args: argparse.Namespace) -> int:
    from dexgrasp_client.errors import InvalidArgument
    from services.perception import evaluation, service

    if (args.split is None) == (args.scenes is None):
        raise InvalidArgument("give exactly one of --split or --scenes")
    if args.scenes:
        from sim_robot.scene import load_scenes

        scenes = load_scenes(args.scenes)
    else:
        from sim_robot.splits import generate

        scenes = generate(args.split, args.count, args.seed)
    size = tuple(int(v) for v in args.size.lower().split("x"))
    overrides = {k: v for k, v in (("segmenter", args.segmenter), ("tracker", args.tracker)) if v}
    if args.target == "local":
        api = service.build_core(service.Settings(**overrides))
    elif overrides:
        raise InvalidArgument("--segmenter/--tracker choose the backends of a local core; a served instance uses "
                              "its own configuration")
    else:
        api = service.client(args.target)
    segmented = scenes if args.segment_scenes < 0 else scenes[: args.segment_scenes]
    try:
        segmentation = evaluation.evaluate_segmentation(api, evaluation.segmentation_items(segmented, size),
                                                        looseness=args.box_looseness, seed=args.seed)
        tracking = []
        for k, scene in enumerate(islice(scenes, args.episodes)):
            record = dict(disturb=k < args.disturbed, camera_size=size)
            episode = (evaluation.cached_episode(args.recordings, scene, args.seed + k, **record) if args.recordings
                       else evaluation.record_episode(scene, args.seed + k, **record))
            tracking.append(evaluation.track_episode(api, episode, robot_masks=args.robot_masks))
            print(f"episode {k + 1}/{args.episodes} {scene.id}: track IoU {tracking[-1]['track_iou']:.3f}"
                  + (f", recovery {tracking[-1]['recovery_s']} s" if "recovery_s" in tracking[-1] else ""))
    finally:
        api.close()
    aggregated = evaluation.aggregate(segmentation, tracking)
    report = dict(split=args.split, scenes_file=args.scenes, count=len(scenes), seed=args.seed, size=list(size),
                  target=args.target, backends=overrides, robot_masks=args.robot_masks, box_looseness=args.box_looseness, aggregated=aggregated,
                  per_item=dict(segmentation=segmentation, tracking=tracking))
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(report, indent=1))
    for cond, figures in aggregated.items():
        print(f"{cond:<34} " + " ".join(f"{k}={v}" for k, v in figures.items()))
    print(f"wrote {args.out}")
    return 0


def register(eval_subparsers: argparse._SubParsersAction) -> None:
    from sim_robot.splits import SPLIT_NAMES

    p = eval_subparsers.add_parser("perception", help="segmentation and tracking IoU against emulator ground truth")
    p.add_argument("--split", choices=list(SPLIT_NAMES), help="generate the scenes of this split")
    p.add_argument("--scenes", help="a scene file instead of --split (docs/scenes.md)")
    p.add_argument("--count", type=int, default=60, help="scenes to generate from --split")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--segment-scenes", type=int, default=-1,
                   help="scenes whose every visible object is segmented (-1: all, 0: skip segmentation)")
    p.add_argument("--box-looseness", dest="box_looseness", type=float, default=0.0,
                   help="segment from boxes whose sides move outwards by up to this share of the box's size "
                        "(0: the ground truth's tight box), as a planner's looser box would")
    p.add_argument("--episodes", type=int, default=0, help="recorded grasp episodes to track (the first scenes)")
    p.add_argument("--disturbed", type=int, default=0, help="of those, how many move the target mid-approach")
    p.add_argument("--recordings", help="keep the recorded episodes in this directory and reuse them when the same "
                                       "scene, seed, disturbance, size and expert come again")
    p.add_argument("--robot-masks", dest="robot_masks", action="store_true",
                   help="tell the tracker where the robot's own arm and hand are seen in each frame (the "
                        "emulator renders it; a real robot renders it from its model and joint states)")
    p.add_argument("--size", default="640x480", help="head camera size WxH")
    p.add_argument("--target", default="local", help="'local' (in-process core) or grpc://HOST:PORT")
    p.add_argument("--segmenter", help="override the configured segmenter (local target only)")
    p.add_argument("--tracker", help="override the configured tracker (local target only)")
    p.add_argument("--out", required=True, help="JSON report to write")
    p.set_defaults(func=_run)
