"""The robot backend on the MuJoCo emulator (`sim_robot`)."""

from __future__ import annotations

import json
from typing import Iterator

import mujoco
import numpy as np

from dexgrasp_client.errors import InvalidArgument, NotFound
from dexgrasp_client.robot import Camera, GroundTruth, Joint, Move, ObjectTruth, RobotDescription
from dexgrasp_client.types import Observation
from sim_robot.emulator import Emulator
from sim_robot.scene import Scene, parse_scenes
from sim_robot.scene_errors import SceneError
from sim_robot.spec import ROBOT


def mask_box(mask: np.ndarray) -> np.ndarray | None:
    """The tight XYXY box of a mask (exclusive right/bottom edges), None when empty."""
    ys, xs = np.nonzero(mask)
    if xs.size == 0:
        return None
    return np.array([xs.min(), ys.min(), xs.max() + 1, ys.max() + 1], dtype=np.float64)


class SimBackend:
    def __init__(self, scene: Scene, *, camera_sizes: dict[str, tuple[int, int]] | None = None, seed: int = 0):
        self.emulator = Emulator(scene, camera_sizes=camera_sizes, seed=seed)
        self._camera_sizes = camera_sizes

    def describe(self) -> RobotDescription:
        sizes = self.emulator.camera_sizes
        return RobotDescription(
            name=ROBOT.name,
            joints=[Joint(j.name, j.lower, j.upper, j.max_speed, j.unit, j.group) for j in ROBOT.joints],
            cameras=[Camera(c.name, *sizes[c.name], c.fovy_deg, c.description) for c in ROBOT.cameras],
            control_hz=ROBOT.control_hz, home=list(ROBOT.home), clock="", scene_id=self.emulator.scene.id)

    def state(self) -> np.ndarray:
        return self.emulator.state()

    def observe(self, include_images: bool, include_robot_mask: bool = False) -> Observation:
        emu = self.emulator
        if not include_images:
            return Observation(state=emu.state(), capture_time=emu.sim_time)
        return Observation(state=emu.state(), capture_time=emu.sim_time, head=emu.render("head"),
                           wrist=emu.render("wrist"),
                           head_robot_mask=emu.robot_mask("head") if include_robot_mask else None)

    def step(self, target: np.ndarray) -> None:
        self.emulator.step(target)

    def time(self) -> float:
        return self.emulator.sim_time

    def reset(self, seed: int, reload_scene: bool) -> None:
        if reload_scene:
            self.emulator.reset(seed)
        else:  # robot home only: objects stay where they are (e.g. after a successful grasp was placed)
            self.emulator.reset_robot(seed)

    def place_motion(self) -> Iterator[np.ndarray]:
        from sim_robot.expert import plan_place

        return iter(plan_place(self.emulator))

    def load_scene(self, scene_json: str, seed: int) -> tuple[str, list[str]]:
        try:
            data = json.loads(scene_json)
        except json.JSONDecodeError as exc:
            raise InvalidArgument(f"scene_json: not valid JSON ({exc})") from None
        try:
            scenes = parse_scenes(data, "scene_json")
        except SceneError as exc:
            raise InvalidArgument(str(exc)) from None
        if len(scenes) != 1:
            raise InvalidArgument(f"scene_json: expected one scene, got {len(scenes)}")
        self.emulator = Emulator(scenes[0], camera_sizes=self._camera_sizes, seed=seed)
        return scenes[0].id, list(self.emulator.object_names)

    def ground_truth(self, include_masks: bool) -> GroundTruth:
        emu = self.emulator
        truth = emu.ground_truth()
        seg = emu.render("head", "segmentation") if include_masks else None
        objects = []
        for i, (name, t) in enumerate(truth.items()):
            mask = seg == i if seg is not None else None
            obj = next(o for o in emu.scene.objects if o.name == name)
            objects.append(ObjectTruth(name, obj.category, t.position, t.bottom_height, t.on_table, t.in_hand,
                                       t.left_table, mask_box(mask) if mask is not None else None, mask))
        return GroundTruth(objects, emu.scene.target or "", emu.sim_time)

    def move_object(self, move: Move) -> None:
        emu = self.emulator
        if move.name not in emu.object_names:
            raise NotFound(f"no object {move.name!r} in scene {emu.scene.id!r}; objects: {emu.object_names}")
        pos, quat = emu.object_pose(move.name)
        turn, new_quat = np.zeros(4), np.zeros(4)
        mujoco.mju_axisAngle2Quat(turn, np.array([0.0, 0.0, 1.0]), move.dyaw)  # about world z
        mujoco.mju_mulQuat(new_quat, turn, quat)
        emu.set_object_pose(move.name, pos + np.array([move.dx, move.dy, 0.0]), new_quat)

    def drop_from_hand(self) -> None:
        self.emulator.drop_from_hand()

    def close(self) -> None:
        self.emulator.close()
