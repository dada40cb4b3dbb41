"""Perception measured against the emulator's ground-truth segmentation (`dexgrasp eval perception`).

Two measurements, both through the perception API (the core in-process or a client of a served instance):
- segmentation: every visible object of every scene, `segment` from its ground-truth box, IoU with its mask;
- tracking: recorded grasp episodes of the scripted expert (head frames and the target's ground-truth mask
  at every 20 Hz step; the hand occludes the object, then lifts it), `start` from the first frame's
  ground-truth box, `step` on every later frame, IoU per frame. With a disturbance the target is shifted on
  the table mid-approach (before the hand closes) and the recovery time is the time from the move to the
  first frame whose IoU is back at `RECOVERED_IOU`.
Results are grouped per condition, "background/lighting".
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from collections import defaultdict
from dataclasses import dataclass
from typing import Any, Iterable, Iterator, Protocol

import numpy as np

from .masks import iou, mask_box

MIN_OBJECT_PIXELS = 30  # objects hidden behind others down to a sliver are not something a planner would box
RECOVERED_IOU = 0.5
DISTURB_STEP = 25  # control step of the move: mid-approach, well before the hand closes (step ~44)
DISTURB_DISTANCE_M = 0.04  # the issue asks for 3–5 cm


class PerceptionAPI(Protocol):
    def segment(self, image: np.ndarray, box: np.ndarray) -> Any: ...
    def start(self, image: np.ndarray, *, mask: np.ndarray | None = None, box: np.ndarray | None = None) -> Any: ...
    def step(self, session_id: str, image: np.ndarray, robot_mask: np.ndarray | None = None) -> Any: ...
    def stop(self, session_id: str) -> None: ...


def condition(scene) -> str:
    return f"{scene.background}/{scene.lighting}"


# --- segmentation ----------------------------------------------------------------------------------------

@dataclass
class SegmentationItem:
    scene_id: str
    condition: str
    object_name: str
    image: np.ndarray
    mask: np.ndarray


def segmentation_items(scenes: Iterable, camera_size: tuple[int, int] | None = None) -> Iterator[SegmentationItem]:
    """Every object of every scene that shows at least `MIN_OBJECT_PIXELS` in the head view."""
    from sim_robot.emulator import Emulator

    sizes = {"head": camera_size} if camera_size else None
    for scene in scenes:
        with Emulator(scene, camera_sizes=sizes) as emu:
            image, seg = emu.render("head"), emu.render("head", "segmentation")
            for index, name in enumerate(emu.object_names):
                mask = seg == index
                if np.count_nonzero(mask) >= MIN_OBJECT_PIXELS:
                    yield SegmentationItem(scene.id, condition(scene), name, image, mask)


def loosened(box: np.ndarray, looseness: float, rng: np.random.Generator, size: tuple[int, int]) -> np.ndarray:
    """The box with each side moved outwards by a uniform share in [0, looseness] of the box's width or height,
    clipped to the image (w, h): a planner's box is rarely the segmentation's tight one."""
    w, h = box[2] - box[0], box[3] - box[1]
    grow = rng.uniform(0.0, looseness, 4) * np.array([w, h, w, h])
    out = box + grow * np.array([-1.0, -1.0, 1.0, 1.0])
    return np.clip(out, 0, [size[0], size[1], size[0], size[1]])


def evaluate_segmentation(api: PerceptionAPI, items: Iterable[SegmentationItem], *, looseness: float = 0.0,
                          seed: int = 0) -> list[dict]:
    """`segment` from each object's tight box, or from a box loosened by up to `looseness` per side."""
    rows = []
    rng = np.random.default_rng(seed)
    for item in items:
        box = mask_box(item.mask)
        if looseness > 0:
            box = loosened(np.asarray(box, dtype=np.float64), looseness, rng, item.mask.shape[::-1])
        start = time.perf_counter()
        result = api.segment(item.image, box)
        ms = (time.perf_counter() - start) * 1e3
        rows.append(dict(scene=item.scene_id, condition=item.condition, object=item.object_name,
                         box=[float(v) for v in box], iou=round(iou(result.mask, item.mask), 4),
                         score=round(float(result.score), 4), latency_ms=round(ms, 2)))
    return rows


# --- tracking --------------------------------------------------------------------------------------------

@dataclass
class RecordedEpisode:
    scene_id: str
    condition: str
    target: str
    frames: list[np.ndarray]  # head RGB, one per control step, the first before any motion
    masks: list[np.ndarray]  # the target's ground-truth head mask per frame
    moved_at: int | None = None  # index of the first frame after the disturbance
    step_period_s: float = 0.05
    robot_masks: list[np.ndarray] | None = None  # where the robot's own arm and hand are seen, per frame


def record_episode(scene, seed: int = 0, *, disturb: bool = False,
                   camera_size: tuple[int, int] | None = None) -> RecordedEpisode:
    """The scripted expert grasping the scene's target, with head frames and ground-truth masks per step.

    With `disturb`, the target is shifted by `DISTURB_DISTANCE_M` in a seeded horizontal direction at
    `DISTURB_STEP` (the expert re-plans and still grasps it there).
    """
    from sim_robot.emulator import Emulator
    from sim_robot.expert import Expert
    from sim_robot.spec import ROBOT

    sizes = {"head": camera_size} if camera_size else None
    target = scene.target or scene.objects[0].name
    rng = np.random.default_rng(seed)
    with Emulator(scene, camera_sizes=sizes, seed=seed) as emu:
        expert = Expert(emu, target, seed=seed)
        frames, masks, robot, moved_at = [], [], [], None
        while True:
            frames.append(emu.render("head"))
            masks.append(emu.object_mask(target))
            robot.append(emu.robot_mask())
            if expert.done:
                break
            if disturb and len(frames) == DISTURB_STEP:
                angle = rng.uniform(0, 2 * math.pi)
                pos, quat = emu.object_pose(target)
                shift = DISTURB_DISTANCE_M * np.array([math.cos(angle), math.sin(angle), 0.0])
                emu.set_object_pose(target, pos + shift, quat)
                moved_at = len(frames)
            emu.step(expert.act())
    return RecordedEpisode(scene.id, condition(scene), target, frames, masks, moved_at, ROBOT.control_period, robot)


def cached_episode(directory, scene, seed: int = 0, *, disturb: bool = False,
                   camera_size: tuple[int, int] | None = None) -> RecordedEpisode:
    """`record_episode`, kept in `directory` and read back when the same scene, seed, disturbance, camera size
    and expert were recorded before: recording is most of a tracking evaluation's time, tracking a few seconds."""
    from pathlib import Path

    from sim_robot.recorder import EXPERT_NAME

    key = json.dumps([scene.model_dump(mode="json"), seed, disturb, camera_size, EXPERT_NAME], sort_keys=True)
    path = Path(directory) / f"{scene.id}-{hashlib.sha1(key.encode()).hexdigest()[:12]}.npz"
    if path.exists():
        with np.load(path) as f:
            if "robot_masks" in f:  # files written before robot masks were recorded are recorded again
                moved = int(f["moved_at"])
                return RecordedEpisode(scene.id, condition(scene), str(f["target"]), list(f["frames"]),
                                       list(f["masks"]), None if moved < 0 else moved, float(f["step_period_s"]),
                                       list(f["robot_masks"]))
    episode = record_episode(scene, seed, disturb=disturb, camera_size=camera_size)
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_suffix(".partial.npz")  # a run stopped mid-write leaves no file that reads as complete
    np.savez_compressed(partial, frames=np.stack(episode.frames), masks=np.stack(episode.masks),
                        robot_masks=np.stack(episode.robot_masks),
                        target=episode.target, step_period_s=episode.step_period_s,
                        moved_at=-1 if episode.moved_at is None else episode.moved_at)
    partial.replace(path)
    return episode


def track_episode(api: PerceptionAPI, episode: RecordedEpisode, *, robot_masks: bool = False) -> dict:
    """Start from the first frame's ground-truth box, step through the rest; per-frame IoU and timings. With
    `robot_masks` each step is told where the robot is seen (the episode's recorded robot masks)."""
    if robot_masks and episode.robot_masks is None:
        raise ValueError(f"episode {episode.scene_id}: recorded without robot masks")
    box = mask_box(episode.masks[0])
    session = api.start(episode.frames[0], box=box)
    ious, step_ms = [iou(session.mask, episode.masks[0])], []
    try:
        robot = episode.robot_masks[1:] if robot_masks else [None] * (len(episode.frames) - 1)
        for frame, truth, seen in zip(episode.frames[1:], episode.masks[1:], robot):
            start = time.perf_counter()
            result = api.step(session.session_id, frame, seen)
            step_ms.append((time.perf_counter() - start) * 1e3)
            ious.append(iou(result.mask, truth))
    finally:
        api.stop(session.session_id)
    row = dict(scene=episode.scene_id, condition=episode.condition, object=episode.target, frames=len(ious),
               track_iou=round(float(np.mean(ious)), 4), min_iou=round(float(np.min(ious)), 4),
               step_ms_p50=round(float(np.median(step_ms)), 2) if step_ms else 0.0,
               ious=[round(v, 3) for v in ious])
    if episode.moved_at is not None:
        after = [i for i in range(episode.moved_at, len(ious)) if ious[i] >= RECOVERED_IOU]
        row["disturbed_at_frame"] = episode.moved_at
        row["recovery_s"] = (round((after[0] - episode.moved_at) * episode.step_period_s, 3) if after else None)
    return row


# --- aggregation -----------------------------------------------------------------------------------------

def aggregate(segmentation: list[dict], tracking: list[dict]) -> dict[str, dict]:
    """Per condition (and "all"): mean_iou and count for segmentation, track_mean_iou (mean over episodes
    of each episode's mean IoU) and recovery figures for tracking."""
    groups: dict[str, dict] = defaultdict(dict)
    by_cond: dict[str, list[dict]] = defaultdict(list)
    for row in segmentation:
        by_cond[row["condition"]].append(row)
    for cond, rows in [*sorted(by_cond.items()), ("all", segmentation)]:
        if rows:
            values = np.array([r["iou"] for r in rows])
            groups[cond].update(mean_iou=round(float(values.mean()), 4), objects=len(rows),
                                iou_below_0_5=int((values < 0.5).sum()),
                                segment_ms_p50=round(float(np.median([r["latency_ms"] for r in rows])), 2))
    by_cond = defaultdict(list)
    for row in tracking:
        by_cond[row["condition"]].append(row)
    for cond, rows in [*sorted(by_cond.items()), ("all", tracking)]:
        if not rows:
            continue
        out = dict(track_mean_iou=round(float(np.mean([r["track_iou"] for r in rows])), 4), episodes=len(rows),
                   step_ms_p50=round(float(np.median([r["step_ms_p50"] for r in rows])), 2))
        disturbed = [r for r in rows if "recovery_s" in r]
        if disturbed:
            times = [r["recovery_s"] for r in disturbed]
            done = [t for t in times if t is not None]
            out.update(disturbed_episodes=len(disturbed), recovered_within_1s=sum(t <= 1.0 for t in done),
                       never_recovered=len(times) - len(done),
                       recovery_s_max=round(max(done), 3) if done else None,
                       recovery_s_p50=round(float(np.median(done)), 3) if done else None)
        groups[cond].update(out)
    return dict(groups)
