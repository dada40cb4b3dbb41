import numpy as np
import pytest

from sim_robot.ik import ArmIK, dls_step, pose_error, rotation_error
from sim_robot.spec import ROBOT
from sim_robot.world import build_model

ARM = [j.name for j in ROBOT.joints if j.group == "arm"]
DOWN = np.column_stack([[1, 0, 0], [0, -1, 0], [0, 0, -1.0]])


@pytest.fixture(scope="module")
def ik() -> ArmIK:
    return ArmIK(build_model(None), "grasp_site", ARM)


def test_rotation_error_is_axis_angle():
    c, s = np.cos(0.3), np.sin(0.3)
    rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    assert rotation_error(np.eye(3), rz) == pytest.approx([0, 0, 0.3])
    assert pose_error(np.zeros(3), np.eye(3), np.ones(3), None)[3:] == pytest.approx(np.zeros(3))


def test_dls_step_solves_well_conditioned_system():
    jac = np.array([[1.0, 0.0], [0.0, 2.0]])
    assert dls_step(jac, np.array([1.0, 2.0]), 1e-6) == pytest.approx([1.0, 1.0], abs=1e-6)


@pytest.mark.parametrize("target", [(0.35, 0.0, 0.1), (0.65, 0.25, 0.05), (0.65, -0.25, 0.05), (0.5, 0.1, 0.3)])
def test_error_decreases_monotonically_to_tolerance(ik, target):
    res = ik.solve(np.array(target), DOWN, np.array(ROBOT.home)[:7], posture=np.array(ROBOT.home)[:7],
                   iterations=200)
    assert all(b < a for a, b in zip(res.history, res.history[1:]))
    assert res.pos_error < 0.005 and np.rad2deg(res.rot_error) < 3.0
    assert np.all(res.q >= ik.lower - 1e-9) and np.all(res.q <= ik.upper + 1e-9)


def test_side_orientation_reachable(ik):
    side = np.column_stack([[0, 1, 0], [0, 0, 1.0], [1, 0, 0]])
    res = ik.solve(np.array([0.5, 0.0, 0.08]), side, np.array(ROBOT.home)[:7], iterations=200)
    assert res.converged
