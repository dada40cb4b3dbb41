import numpy as np
import pytest

from sim_robot.emulator import Emulator
from sim_robot.expert import Expert, NoiseConfig, plan_grasp, plan_place, run_episode
from sim_robot.primitive_scenes import PrimitiveBuilder, PrimitiveObject, PrimitiveScene
from sim_robot.spec import ROBOT


def _one(obj: PrimitiveObject) -> Emulator:
    return Emulator(PrimitiveScene(id=obj.name, objects=[obj], target=obj.name), builder=PrimitiveBuilder())


FIXED = [
    PrimitiveObject("bottle", "cylinder", (0.03, 0.1), 0.55, 0.1, mass=0.3),
    PrimitiveObject("box", "box", (0.025, 0.05, 0.04), 0.45, -0.1, yaw=0.4, mass=0.15),
    PrimitiveObject("can", "cylinder", (0.03, 0.05), 0.6, -0.15, mass=0.2),
]


def test_top_for_low_side_for_tall():
    assert plan_grasp(_one(FIXED[0]), "bottle").kind == "side"
    assert plan_grasp(_one(FIXED[1]), "box").kind == "top"


def test_actions_respect_speed_limits():
    em = _one(FIXED[1])
    ex = Expert(em, "box", seed=1)
    prev = em.state()
    while not ex.done:
        a = ex.act()
        assert np.all(np.abs(a - prev) <= ROBOT.max_speed * ROBOT.control_period + 1e-9)
        assert np.all(a >= ROBOT.lower) and np.all(a <= ROBOT.upper)
        prev = a
        em.step(a)
    assert 70 <= ex.t <= 90


@pytest.mark.parametrize("obj", FIXED, ids=lambda o: o.name)
def test_expert_grasps_fixed_objects(obj):
    res = run_episode(_one(obj), obj.name, seed=0, hold_seconds=2.0)
    assert res.success, res.reason
    assert res.actions.shape == (res.steps, 13)


@pytest.mark.slow
@pytest.mark.parametrize("obj", FIXED, ids=lambda o: o.name)
def test_expert_full_hold_and_place(obj):
    em = _one(obj)
    res = run_episode(em, obj.name, seed=1, hold_seconds=20.0)
    assert res.success, res.reason
    actions = plan_place(em)
    for a in actions:
        em.step(a)
    gt = em.ground_truth()[obj.name]
    assert not gt.in_hand
    assert em.state()[:7] == pytest.approx(np.array(ROBOT.home)[:7], abs=0.05)
