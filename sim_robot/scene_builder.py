"""Turn a `Scene` into MuJoCo: objects as free bodies, the table's background, the lights and camera overrides.

`populate` edits an `MjSpec` that already holds the world (table, robot, cameras) before it is compiled;
`animate_lighting` runs every control step after compiling, for lightings that move (disco).
"""

from __future__ import annotations

import mujoco
import numpy as np

from sim_robot import lighting
from sim_robot.backgrounds import TABLE_GEOM, apply_background
from sim_robot.objects import add_object, body_name
from sim_robot.scene import TABLE_X, TABLE_Y, TABLE_Z, WORKSPACE_X, CameraOverride, Scene
from sim_robot.scene_errors import SceneError
from sim_robot.spec import ROBOT

_TABLE_THICKNESS = 0.04  # [m]


def table_only_spec() -> mujoco.MjSpec:
    """A world with just the table and a head camera: for previewing scenes and testing without the robot.

    The real world (table, arm, hand, cameras) is built by sim_robot.world; this stand-in follows the same
    conventions (a box geom "table_top" whose top face is z = 0, a camera "head" behind the arm base).
    """
    spec = mujoco.MjSpec()
    spec.worldbody.add_geom(
        name="table_top",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[(TABLE_X[1] - TABLE_X[0]) / 2, (TABLE_Y[1] - TABLE_Y[0]) / 2, _TABLE_THICKNESS / 2],
        pos=[(TABLE_X[0] + TABLE_X[1]) / 2, (TABLE_Y[0] + TABLE_Y[1]) / 2, TABLE_Z - _TABLE_THICKNESS / 2],
    )
    head = ROBOT.camera("head")
    cam = spec.worldbody.add_camera(name="head", pos=[-0.1, 0.0, 0.8], fovy=head.fovy_deg)
    cam.resolution = [head.width, head.height]
    cam.quat = _look_at_quat(np.array([-0.1, 0.0, 0.8]), np.array([sum(WORKSPACE_X) / 2, 0.0, TABLE_Z]))
    return spec


def _look_at_quat(pos: np.ndarray, lookat: np.ndarray) -> list[float]:
    """Orientation of a MuJoCo camera at pos looking at lookat, image up as close to +z as it can be."""
    forward = lookat - pos
    norm = np.linalg.norm(forward)
    if norm < 1e-9:
        raise SceneError(f"camera lookat {lookat.tolist()} coincides with its pos")
    forward /= norm
    # Looking straight down, "up" is undefined; pick +x so the image's top is the far side of the table.
    up = np.array([0.0, 0.0, 1.0]) if abs(forward[2]) < 0.999 else np.array([1.0, 0.0, 0.0])
    right = np.cross(forward, up)
    right /= np.linalg.norm(right)
    cam_up = np.cross(right, forward)
    # MuJoCo cameras look along their −z axis with +y up in the image.
    mat = np.column_stack([right, cam_up, -forward])
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, mat.flatten())
    return quat.tolist()


def apply_camera_override(spec: mujoco.MjSpec, name: str, override: CameraOverride) -> None:
    cam = spec.camera(name)
    if cam is None:
        raise SceneError(f"scene overrides camera {name!r} but the spec has none; cameras: "
                         f"{[c.name for c in spec.cameras]}")  # fmt: skip
    if override.pos is not None:
        cam.pos = list(override.pos)
    if override.lookat is not None:
        # A looked-at point replaces any tracking mode: the camera becomes fixed in its parent body.
        cam.mode = mujoco.mjtCamLight.mjCAMLIGHT_FIXED
        cam.quat = _look_at_quat(np.asarray(cam.pos, dtype=float), np.asarray(override.lookat, dtype=float))
    if override.fovy is not None:
        cam.fovy = override.fovy
    if override.size is not None:
        cam.resolution = list(override.size)


def populate(spec: mujoco.MjSpec, scene: Scene) -> None:
    """Add the scene's objects, background, lights and camera overrides to `spec` (before compiling).

    Objects become free bodies named f"obj/{name}" resting on z = 0 at their pose; the geom named "table_top"
    gets the background's material; lights already in the spec are switched off in favour of the scene's.
    Cameras "head" and "wrist" take the scene's overrides when the spec has them.
    """
    existing = {b.name for b in spec.bodies}
    clash = [o.name for o in scene.objects if body_name(o.name) in existing]
    if clash:
        raise SceneError(f"scene {scene.id!r}: the spec already has bodies for objects {clash}")
    for obj in scene.objects:
        add_object(spec, obj)
    if spec.geom(TABLE_GEOM) is None:
        raise SceneError(f"scene {scene.id!r}: the spec has no geom {TABLE_GEOM!r} to carry the background")
    apply_background(spec, scene.background)
    lighting.add_lights(spec, scene.lighting)
    for name, override in scene.cameras.items():
        if spec.camera(name) is None:
            continue  # a wrist override on a model without a hand is harmless; the scene still loads
        apply_camera_override(spec, name, override)


def animate_lighting(model: mujoco.MjModel, data: mujoco.MjData, scene: Scene) -> None:
    """Advance the scene's lighting to data.time; call once per control step (a no-op unless it moves)."""
    lighting.animate(model, data, scene.lighting)
