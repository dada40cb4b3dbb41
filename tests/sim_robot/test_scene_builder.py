"""populate / animate_lighting: objects, backgrounds, lights and cameras land in the MuJoCo model."""

from __future__ import annotations

import itertools
from pathlib import Path

import mujoco
import numpy as np
import pytest

from sim_robot.backgrounds import BACKGROUND_NAMES, TABLE_GEOM, background_image
from sim_robot.lighting import LIGHTING_NAMES, get_lighting, light_name
from sim_robot.scene import TABLE_X, TABLE_Y, WORKSPACE_X, WORKSPACE_Y, Scene, load_scenes
from sim_robot.scene_builder import animate_lighting, populate, table_only_spec
from sim_robot.scene_errors import SceneError, UnknownNameError
from sim_robot.splits import generate

SCENE = generate("unseen-objects", 1, seed=11)[0]


def _with(scene: Scene, **changes) -> Scene:
    return Scene.model_validate({**scene.model_dump(), **changes})


def _build(scene: Scene) -> tuple[mujoco.MjModel, mujoco.MjData]:
    spec = table_only_spec()
    populate(spec, scene)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def _renderer(model, w=96, h=72):
    try:
        return mujoco.Renderer(model, h, w)
    except Exception as err:  # no GL context on this machine (run with MUJOCO_GL=egl)
        pytest.skip(f"offscreen rendering unavailable: {err}")


def test_objects_become_free_bodies_at_their_pose():
    model, data = _build(SCENE)
    for obj in SCENE.objects:
        body = data.body(f"obj/{obj.name}")
        assert model.body_jntnum[body.id] == 1
        assert model.jnt_type[model.body_jntadr[body.id]] == mujoco.mjtJoint.mjJNT_FREE
        assert body.xpos == pytest.approx([obj.pose.x, obj.pose.y, obj.half_extents[2]])


def test_background_material_on_the_table():
    for name in ("white_table", "calibration_board"):
        model, _ = _build(_with(SCENE, background=name))
        geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, TABLE_GEOM)
        mat = model.geom_matid[geom]
        assert mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_MATERIAL, mat) == f"background/{name}"


def test_backgrounds_are_visibly_distinct():
    stats = {}
    for name in BACKGROUND_NAMES:
        img = background_image(name, TABLE_X, TABLE_Y).astype(float)
        # The workspace region, where the head camera looks.
        rows = slice(round((TABLE_Y[1] - WORKSPACE_Y[1]) * 400), round((TABLE_Y[1] - WORKSPACE_Y[0]) * 400))
        cols = slice(round((WORKSPACE_X[0] - TABLE_X[0]) * 400), round((WORKSPACE_X[1] - TABLE_X[0]) * 400))
        patch = img[rows, cols]
        grey = patch.mean(axis=2)
        # Colour, contrast, and edge direction (stripes and checkers share colour and contrast, not edges).
        edges = 4 * np.array([np.abs(np.diff(grey, axis=1)).mean(), np.abs(np.diff(grey, axis=0)).mean()])
        stats[name] = np.concatenate([patch.mean(axis=(0, 1)), patch.std(axis=(0, 1)), edges])
    for a, b in itertools.combinations(BACKGROUND_NAMES, 2):
        assert np.linalg.norm(stats[a] - stats[b]) > 25, (a, b)


def test_pad_lies_under_the_workspace_in_the_render():
    top_down = {"head": {"pos": (0.5, 0.0, 1.2), "lookat": (0.5, 0.0, 0.0), "fovy": 40}}
    model, data = _build(_with(SCENE, objects=[], target=None, background="black_mouse_pad", cameras=top_down))
    renderer = _renderer(model, 64, 64)
    renderer.update_scene(data, camera="head")
    img = renderer.render().astype(float)
    renderer.close()
    assert img[28:36, 28:36].mean() < 60  # the pad (black) at the workspace centre
    assert img[28:36, :3].mean() > 150 and img[28:36, -3:].mean() > 150  # white table at y = ±0.4


def test_lightings_add_named_lights_and_replace_existing_ones():
    spec = table_only_spec()
    spec.worldbody.add_light(name="ceiling", pos=[0, 0, 3])
    populate(spec, _with(SCENE, lighting="lamp"))
    model = spec.compile()
    assert model.light_active[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_LIGHT, "ceiling")] == 0
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_LIGHT, light_name("lamp", 0)) >= 0


def test_lightings_look_different():
    means = {}
    for name in LIGHTING_NAMES:
        model, data = _build(_with(SCENE, lighting=name))
        renderer = _renderer(model)
        renderer.update_scene(data, camera="head")
        means[name] = renderer.render().reshape(-1, 3).mean(axis=0)
        renderer.close()
    bright = {k: v.mean() for k, v in means.items()}
    assert bright["dark"] < 0.4 * bright["white"]
    assert bright["lamp"] < bright["white"] and means["lamp"][0] > 1.3 * means["lamp"][2]  # warm
    for name in ("disco", "lamp", "dark"):
        assert np.linalg.norm(means[name] - means["white"]) > 30, name


def test_disco_lights_move_and_change_colour():
    scene = _with(SCENE, lighting="disco")
    model, data = _build(scene)
    lid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_LIGHT, light_name("disco", 0))
    seen = []
    for t in (0.0, 0.7, 1.4):
        data.time = t
        animate_lighting(model, data, scene)
        mujoco.mj_forward(model, data)
        seen.append((data.light_xpos[lid].copy(), model.light_diffuse[lid].copy(), data.light_xdir[lid].copy()))
    for (p0, c0, d0), (p1, c1, d1) in itertools.pairwise(seen):
        assert np.linalg.norm(p1 - p0) > 0.05 and np.linalg.norm(c1 - c0) > 0.1 and np.linalg.norm(d1 - d0) > 0.01


def test_static_lighting_does_not_change():
    model, data = _build(SCENE)
    before = model.light_pos.copy(), model.light_diffuse.copy()
    data.time = 3.0
    animate_lighting(model, data, SCENE)
    assert np.array_equal(model.light_pos, before[0]) and np.array_equal(model.light_diffuse, before[1])


def test_camera_overrides():
    pos, lookat = (0.0, -0.3, 0.9), (0.5, 0.05, 0.0)
    scene = _with(SCENE, cameras={"head": {"pos": pos, "lookat": lookat, "fovy": 50, "size": [320, 240]},
                                  "wrist": {"fovy": 70}})  # fmt: skip
    model, data = _build(scene)  # the stand-in world has no wrist camera: that override is skipped
    cam = data.cam("head")
    assert cam.xpos == pytest.approx(pos)
    forward = -cam.xmat.reshape(3, 3)[:, 2]
    want = np.subtract(lookat, pos) / np.linalg.norm(np.subtract(lookat, pos))
    assert forward == pytest.approx(want, abs=1e-6)
    assert cam.xmat.reshape(3, 3)[2, 1] > 0  # image up points upwards
    assert model.cam_fovy[cam.id] == pytest.approx(50)
    assert list(model.cam_resolution[cam.id]) == [320, 240]


def test_populate_errors():
    spec = mujoco.MjSpec()
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[1, 1, 0.1])
    with pytest.raises(SceneError, match="no geom 'table_top'"):
        populate(spec, SCENE)
    spec = table_only_spec()
    populate(spec, SCENE)
    with pytest.raises(SceneError, match="already has bodies"):
        populate(spec, SCENE)
    with pytest.raises(UnknownNameError, match="did you mean 'disco'"):
        get_lighting("disko")


def test_example_scenes_build():
    root = Path(__file__).resolve().parents[2] / "examples" / "scenes"
    for path in sorted(root.glob("*")):
        for scene in load_scenes(path):
            model, data = _build(scene)
            for _ in range(250):
                animate_lighting(model, data, scene)
                mujoco.mj_step(model, data)
            assert np.all(np.isfinite(data.qpos)) and all(w.number == 0 for w in data.warning), scene.id
