"""The compiled robot model agrees with sim_robot/spec.py and behaves like a hand on an arm."""

import mujoco
import numpy as np
import pytest

from sim_robot.spec import ROBOT
from sim_robot.world import build_model


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return build_model(None)


def test_joints_and_actuators_match_spec(model):
    for j in ROBOT.joints:
        jid = model.joint(j.name).id
        assert model.jnt_range[jid].tolist() == pytest.approx([j.lower, j.upper]), j.name
    # Actuators are in spec order and their control ranges equal the joint ranges.
    names = [model.actuator(i).name for i in range(model.nu)]
    assert names == list(ROBOT.joint_names)
    for i, j in enumerate(ROBOT.joints):
        assert model.actuator(i).trnid[0] == model.joint(j.name).id
        assert model.actuator_ctrlrange[i].tolist() == pytest.approx([j.lower, j.upper])
    assert model.opt.timestep == pytest.approx(ROBOT.physics_timestep)
    assert len(ROBOT.home) == ROBOT.dof
    assert np.all(ROBOT.lower <= np.array(ROBOT.home)) and np.all(np.array(ROBOT.home) <= ROBOT.upper)


def test_cameras_and_sites_exist(model):
    for cam in ROBOT.cameras:
        assert model.cam_fovy[model.camera(cam.name).id] == pytest.approx(cam.fovy_deg)
    model.site("grasp_site")
    model.geom("table_top")
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST


def test_no_weld_or_connect_constraints(model):
    # Grasps must hold by contact and friction only: the only equalities are the finger couplings.
    assert all(t == mujoco.mjtEq.mjEQ_JOINT for t in model.eq_type)
    for e in range(model.neq):
        assert model.body(model.jnt_bodyid[model.eq_obj1id[e]]).name.split("_")[0] in (
            "index", "middle", "ring", "little", "thumb")


def test_visual_and_collision_geoms_are_separate(model):
    for g in range(model.ngeom):
        if model.geom_group[g] == 2:
            assert model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0


def test_fingers_curl_when_hand_closes(model):
    data = mujoco.MjData(model)
    home = np.array(ROBOT.home)
    act = [model.actuator(n).id for n in ROBOT.joint_names]
    data.qpos[[model.jnt_qposadr[model.joint(n).id] for n in ROBOT.joint_names]] = home
    closed = home.copy()
    closed[ROBOT.hand_slice] = ROBOT.upper[ROBOT.hand_slice]
    data.ctrl[act] = closed
    mujoco.mj_step(model, data, nstep=1000)
    for finger in ("index", "middle", "ring", "little"):
        q1 = data.qpos[model.jnt_qposadr[model.joint(finger).id]]
        q2 = data.qpos[model.jnt_qposadr[model.joint(f"{finger}_2").id]]
        q3 = data.qpos[model.jnt_qposadr[model.joint(f"{finger}_3").id]]
        assert q1 == pytest.approx(1.6, abs=0.05), finger
        assert q2 > 1.2 and q3 > 0.9, (finger, q2, q3)  # distal phalanges follow through the couplings
    assert data.qpos[model.jnt_qposadr[model.joint("thumb_2").id]] > 1.0


def test_arm_tracks_targets(model):
    data = mujoco.MjData(model)
    act = [model.actuator(n).id for n in ROBOT.joint_names]
    qadr = [model.jnt_qposadr[model.joint(n).id] for n in ROBOT.joint_names]
    target = np.array(ROBOT.home)
    target[:7] += np.array([0.3, -0.2, 0.2, -0.3, 0.3, 0.3, 0.5])
    data.qpos[qadr] = ROBOT.home
    data.ctrl[act] = target
    mujoco.mj_step(model, data, nstep=1000)
    assert np.abs(data.qpos[qadr][:7] - target[:7]).max() < 0.01
