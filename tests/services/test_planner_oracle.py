"""The oracle backend reads ground truth from a provider, never from an imported emulator."""

import numpy as np

from dexgrasp_client.robot import GroundTruth, ObjectTruth
from services.planner.core import Planner
from services.planner.oracle_backend import OracleBackend
from services.planner.workspace import DEFAULT_WORKSPACE

IMAGE = np.zeros((480, 640, 3), np.uint8)


def _truth(can_on_table=True, can_in_hand=False):
    def obj(name, category, box, on_table=True, in_hand=False):
        return ObjectTruth(name, category, np.zeros(3), 0.0, on_table, in_hand, False, np.array(box, float))
    return GroundTruth([obj("red_soda_can_01", "can", [300, 200, 340, 260], can_on_table, can_in_hand),
                        obj("green_apple_01", "fruit", [100, 210, 130, 240])], "red_soda_can_01", 0.0)


def test_oracle_answers_from_ground_truth():
    state = {"truth": _truth()}
    planner = Planner(OracleBackend(lambda: state["truth"]), DEFAULT_WORKSPACE)
    assert planner.propose("Clear the table", IMAGE, IMAGE).instruction == "Grasp the red soda can."
    np.testing.assert_allclose(planner.ground("Grasp the red soda can.", IMAGE).box, [300, 200, 340, 260])
    np.testing.assert_allclose(planner.ground("Grasp the green apple.", IMAGE).box, [100, 210, 130, 240])
    assert planner.verify("Grasp the red soda can.", IMAGE, IMAGE).success is False
    assert planner.check_completion("Grasp all cans", IMAGE, IMAGE).done is False
    state["truth"] = _truth(can_on_table=False, can_in_hand=True)
    assert planner.verify("Grasp the red soda can.", IMAGE, IMAGE).success is True
    assert planner.check_completion("Grasp all cans", IMAGE, IMAGE).done is True
    assert planner.check_completion("Clear the table", IMAGE, IMAGE).done is False
    assert planner.propose("Clear the table", IMAGE, IMAGE).trace.backend == "oracle"
