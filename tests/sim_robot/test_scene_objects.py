"""Procedural object families in MuJoCo: they compile, rest still on the table, weigh what they say, cups hold."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from sim_robot import library
from sim_robot.objects import add_object, body_name, layout
from sim_robot.scene import SHAPE_FAMILIES, CupShape, Pose, SceneObject
from sim_robot.scene_builder import table_only_spec


def _one_per_family() -> list[SceneObject]:
    found: dict[str, SceneObject] = {}
    for o in library.unseen_objects() + library.seen_objects():
        found.setdefault(o.shape.family, o)
    # A textured object and a mug (the composite with a handle) are exercised too.
    found["textured"] = next(o for o in library.unseen_objects() if o.texture is not None)
    found["mug"] = next(o for o in library.unseen_objects() if getattr(o.shape, "handle", False))
    return list(found.values())


def _rest(obj: SceneObject, seconds: float = 1.0) -> tuple[mujoco.MjModel, mujoco.MjData, np.ndarray]:
    spec = table_only_spec()
    add_object(spec, obj.model_copy(update={"pose": Pose(x=0.5, y=0.05, yaw=0.7)}))
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    start = data.qpos.copy()
    for _ in range(round(seconds / model.opt.timestep)):
        mujoco.mj_step(model, data)
    return model, data, start


def test_library_covers_every_family():
    assert {o.shape.family for o in _one_per_family()} == set(SHAPE_FAMILIES)


@pytest.mark.parametrize("obj", _one_per_family(), ids=lambda o: f"{o.shape.family}-{o.name}")
def test_object_rests_still_for_one_second(obj):
    model, data, start = _rest(obj)
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
    assert all(w.number == 0 for w in data.warning), [(i, w.number) for i, w in enumerate(data.warning) if w.number]
    assert np.linalg.norm(data.qpos[:3] - start[:3]) < 2e-3  # settling into contact is sub-millimetre
    angle = 2 * math.acos(min(1.0, abs(float(np.dot(data.qpos[3:7], start[3:7])))))
    assert angle < 0.02
    assert np.linalg.norm(data.qvel) < 1e-2


@pytest.mark.parametrize("obj", _one_per_family(), ids=lambda o: f"{o.shape.family}-{o.name}")
def test_geometry_matches_the_declared_mass_and_extents(obj):
    spec = table_only_spec()
    add_object(spec, obj)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body_name(obj.name))
    assert model.body_mass[bid] == pytest.approx(obj.mass, rel=1e-6)
    geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == bid]
    assert len(geoms) == len(layout(obj.shape))
    assert all(model.geom_condim[g] in (4, 6) for g in geoms)
    assert all(model.geom_friction[g][0] == pytest.approx(obj.friction) for g in geoms)
    # Each geom's world-frame z extent from MuJoCo's own bounding box: the object spans z = 0 .. 2 * hz.
    lo, hi = [], []
    for g in geoms:
        centre, half = model.geom_aabb[g][:3], model.geom_aabb[g][3:]
        R = data.geom_xmat[g].reshape(3, 3)
        mid = data.geom_xpos[g] + R @ centre
        ext = np.abs(R) @ half
        lo.append(mid - ext)
        hi.append(mid + ext)
    lo, hi = np.min(lo, axis=0), np.max(hi, axis=0)
    assert lo[2] == pytest.approx(0.0, abs=1e-6)
    assert hi[2] == pytest.approx(2 * obj.half_extents[2], abs=1e-6)


def test_textured_object_gets_a_material():
    obj = next(o for o in library.unseen_objects() if o.texture is not None)
    spec = table_only_spec()
    add_object(spec, obj)
    model = spec.compile()
    mat = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_MATERIAL, body_name(obj.name))
    assert mat >= 0 and model.mat_texid[mat][mujoco.mjtTextureRole.mjTEXROLE_RGB] >= 0


def test_cup_is_hollow():
    cup = SceneObject(
        name="cup",
        category="cup",
        shape=CupShape(radius=0.04, height=0.1),
        color=(1, 1, 1, 1),
        color_name="white",
        mass=0.2,
        pose=Pose(x=0.5, y=0.0),
    )
    spec = table_only_spec()
    add_object(spec, cup)
    ball = spec.worldbody.add_body(name="pebble", pos=[0.5, 0.0, 0.14])
    ball.add_freejoint()
    radius = 0.012
    ball.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[radius, 0, 0], mass=0.01, condim=4)
    model = spec.compile()
    data = mujoco.MjData(model)
    for _ in range(round(1.5 / model.opt.timestep)):
        mujoco.mj_step(model, data)
    x, y, z = data.body("pebble").xpos
    inner = cup.shape.radius - cup.shape.wall_thickness
    assert math.hypot(x - 0.5, y) < inner  # inside the wall ring
    # It fell through the open top onto the base, well below the rim.
    assert z == pytest.approx(cup.shape.base_thickness + radius, abs=2e-3)
    assert np.all(np.isfinite(data.qpos)) and all(w.number == 0 for w in data.warning)
