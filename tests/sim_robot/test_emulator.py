import mujoco
import numpy as np
import pytest

from sim_robot.emulator import Emulator, Observation
from sim_robot.splits import generate
from sim_robot.spec import ROBOT
from sim_robot.success import SuccessDetector, hold_test
from sim_test_scenes import three_objects

SMALL = {"head": (160, 120), "wrist": (96, 96)}


@pytest.fixture()
def em() -> Emulator:
    e = Emulator(three_objects(), camera_sizes=SMALL)
    yield e
    e.close()


def test_reset_state_is_home(em):
    assert em.state().shape == (13,) and em.state().dtype == np.float64
    assert em.state() == pytest.approx(np.array(ROBOT.home), abs=1e-6)
    gt = em.ground_truth()
    assert set(gt) == {"can", "block", "ball"}
    assert all(t.on_table and not t.in_hand and not t.left_table for t in gt.values())


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_random_controls_step_cleanly(seed):
    em = Emulator(generate("unseen-objects", seed + 1)[seed])
    rng = np.random.default_rng(seed)
    a = np.array(ROBOT.home)
    for _ in range(int(1.0 / ROBOT.control_period)):
        a = np.clip(a + rng.uniform(-0.1, 0.1, 13), ROBOT.lower, ROBOT.upper)
        em.step(a)
    assert np.all(np.isfinite(em.data.qpos)) and np.all(np.isfinite(em.data.qvel))
    assert all(w.number == 0 for w in em.data.warning), [w.number for w in em.data.warning]
    assert em.sim_time == pytest.approx(1.0)


def test_renders_have_shapes_and_dtypes(em):
    obs = em.observe()
    assert isinstance(obs, Observation)
    assert obs.head_rgb.shape == (120, 160, 3) and obs.head_rgb.dtype == np.uint8
    assert obs.wrist_rgb.shape == (96, 96, 3) and obs.wrist_rgb.dtype == np.uint8
    depth = em.render("head", "depth")
    assert depth.shape == (120, 160) and depth.dtype == np.float32
    assert 0.3 < float(np.median(depth)) < 3.0  # metres to the table
    seg = em.render("head", "segmentation")
    assert seg.dtype == np.int32 and set(np.unique(seg)) <= {-1, 0, 1, 2}
    for name in em.object_names:
        assert em.object_mask(name).sum() > 10, name


def test_segmentation_equals_mujoco_renderers_segmentation_mode():
    # The emulator decodes the id-colour pass itself; it must label every pixel as mujoco.Renderer's own
    # segmentation mode does, in a cluttered library scene with the arm in view of the wrist camera.
    em = Emulator(generate("unseen-objects", 3)[2], camera_sizes=SMALL)
    for cam in ("head", "wrist"):
        w, h = em.camera_sizes[cam]
        ref = mujoco.Renderer(em.model, height=h, width=w)
        ref.enable_segmentation_rendering()
        ref.update_scene(em.data, camera=cam)
        ids, types = ref.render()[..., 0], ref.render()[..., 1]
        ref.close()
        is_geom = (types == int(mujoco.mjtObj.mjOBJ_GEOM)) & (ids >= 0)
        np.testing.assert_array_equal(em._segment_geoms(cam), np.where(is_geom, ids, -1))
        assert len(np.unique(ids)) >= 3  # the table and robot (wrist), objects (head)
        expected = np.where(is_geom, em._geom_obj[np.where(is_geom, ids, 0)], -1)
        np.testing.assert_array_equal(em.render(cam, "segmentation"), expected)
        target = em.object_names.index(em.scene.target)
        np.testing.assert_array_equal(em.object_mask(em.scene.target, cam), expected == target)
    em.close()


def test_resting_objects_fall_asleep_and_the_robot_never_does(em):
    # MuJoCo sleeping islands (scene.xml): objects at rest leave the pipeline; the actuated arm stays awake.
    for _ in range(20):
        em.step(em.home)
    m, asleep = em.model, em.data.tree_asleep >= 0
    assert not asleep[m.body_treeid[m.body("link1").id]]
    assert all(asleep[m.body_treeid[m.body(f"obj/{n}").id]] for n in em.object_names)
    em.set_object_pose("ball", np.array([0.6, -0.15, 0.1]))  # moving an object wakes it: it falls
    em.step(em.home)
    assert not em.data.tree_asleep[m.body_treeid[m.body("obj/ball").id]] >= 0
    assert em.object_pose("ball")[0][2] < 0.1


def test_unknown_names_list_the_choices(em):
    with pytest.raises(KeyError, match="available"):
        em.object_pose("nope")
    with pytest.raises(KeyError, match="available"):
        em.render("nope")
    with pytest.raises(ValueError, match="13"):
        em.step(np.zeros(3))


def test_deterministic_given_seed():
    runs = []
    for _ in range(2):
        em = Emulator(generate("train", 6)[5], seed=3)
        rng = np.random.default_rng(0)
        a = np.array(ROBOT.home)
        for _ in range(10):
            a = np.clip(a + rng.uniform(-0.1, 0.1, 13), ROBOT.lower, ROBOT.upper)
            em.step(a)
        runs.append(em.data.qpos.copy())
    assert np.array_equal(runs[0], runs[1])


def test_set_object_pose_and_success_detector(em):
    # An object placed in the air falls: detector never reports success; lifted and resting differ.
    em.set_object_pose("ball", [0.6, -0.15, 0.3], [1, 0, 0, 0])
    assert em.ground_truth()["ball"].bottom_height == pytest.approx(0.27, abs=1e-3)
    det = SuccessDetector("ball", hold_seconds=0.5)
    assert not det.update(em)  # in the air, not yet held long enough
    ok, reason = hold_test(em, "ball", em.last_action(), seconds=1.0)
    assert not ok and "dropped" in reason
    assert em.ground_truth()["ball"].on_table
    ok, reason = hold_test(em, "can", seconds=1.0)
    assert not ok and "not lifted" in reason


def test_held_object_is_held_by_friction_only(em):
    from sim_robot.expert import NoiseConfig, run_episode

    res = run_episode(em, "can", seed=0, noise=NoiseConfig.none(), hold_seconds=1.0)
    assert res.success, res.reason
    gt = em.ground_truth()["can"]
    assert gt.in_hand and gt.bottom_height > 0.1
    assert "thumb" in em.hand_touching("can")
    assert all(t == mujoco.mjtEq.mjEQ_JOINT for t in em.model.eq_type)  # no weld to the object
    em.drop_from_hand()
    for _ in range(20):
        em.step(em.last_action())
    assert em.ground_truth()["can"].bottom_height < 0.05


def test_reset_robot_keeps_the_objects_and_the_clock(em):
    # Move the arm, close the hand and put the block somewhere else, then send only the robot home.
    target = em.home
    target[:7] += 0.2
    target[ROBOT.hand_slice] = ROBOT.upper[ROBOT.hand_slice]
    em.set_object_pose("block", [0.55, 0.2, 0.1], [0.92, 0.0, 0.0, 0.39])
    for _ in range(10):
        em.step(target)
    assert np.abs(em.state() - em.home).max() > 0.1
    poses, now = {n: em.object_pose(n) for n in em.object_names}, em.sim_time
    em.reset_robot(seed=5)
    assert em.state() == pytest.approx(em.home, abs=1e-6) and em.last_action() == pytest.approx(em.home)
    hand = em.state()[ROBOT.hand_slice]
    assert hand[1:] == pytest.approx(ROBOT.lower[ROBOT.hand_slice][1:], abs=1e-6), "fingers open"
    for name, (pos, quat) in poses.items():
        assert np.allclose(em.object_pose(name)[0], pos, atol=1e-12) and np.allclose(em.object_pose(name)[1], quat)
    assert not em.data.qvel.any(), "robot and objects at rest"
    assert em.sim_time == now


def test_fork_is_a_private_copy_of_the_world_now(em):
    target = em.home
    target[:7] += 0.2
    for _ in range(5):
        em.step(target)
    state, time, poses = em.state(), em.sim_time, {n: em.object_pose(n)[0] for n in em.object_names}
    twin = em.fork()
    assert twin.state() == pytest.approx(state) and twin.sim_time == time
    twin.set_object_pose("block", [0.6, -0.2, 0.1])
    for _ in range(5):
        twin.step(em.home)
    twin.render("head")
    assert em.state() == pytest.approx(state) and em.sim_time == time, "the original did not move"
    assert all(np.array_equal(em.object_pose(n)[0], p) for n, p in poses.items())
    # Same state, same actions: the copy's future is the original's (what a look-ahead relies on).
    again = em.fork()
    for _ in range(5):
        again.step(em.home)
        em.step(em.home)
    assert np.array_equal(again.data.qpos, em.data.qpos)
