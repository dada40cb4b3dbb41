import numpy as np
import pytest

from sim_robot import library
from sim_robot.emulator import Emulator
from sim_robot.expert import (_THUMB_TIP_DX, _THUMB_TIP_X0, Expert, GraspStrategy, plan_grasp, plan_place,
                               run_episode)
from sim_robot.scene import SHAPE_FAMILIES, WORKSPACE_Y, BoxShape, CylinderShape, Scene, carried_off
from sim_robot.spec import ROBOT
from sim_test_scenes import BOX, first_of_family, library_object_at, obj


def _one(o) -> Emulator:
    return Emulator(Scene(id=o.name, objects=[o], target=o.name))


BOTTLE = obj("bottle", CylinderShape(radius=0.03, height=0.2), 0.55, 0.1, mass=0.3, category="bottle")

# One fixed real-library scene per object family: the family's first seen object, alone, at one of the
# single-object locations (turned a little so the grasp is not axis-aligned). All seen balls are 7.6-8.4 cm,
# a known weak spot (see README), so the sphere family uses the first unseen ball under 7 cm here.
FAMILY_POSES = [(0.5, 0.0, 0.3), (0.425, -0.125, -0.6), (0.425, 0.125, 1.2), (0.575, -0.125, 2.0),
                (0.575, 0.125, -2.4)]
_SMALL_BALL = next(o for o in library.unseen_objects() if o.shape.family == "sphere" and o.shape.radius <= 0.035)
FAMILY_SCENES = {f: library_object_at(_SMALL_BALL.name if f == "sphere" else first_of_family(f).name,
                                      *FAMILY_POSES[i % len(FAMILY_POSES)])
                 for i, f in enumerate(SHAPE_FAMILIES)}


def test_top_for_low_side_for_tall():
    assert plan_grasp(_one(BOTTLE), "bottle").kind == "side"
    assert plan_grasp(_one(BOX), "box").kind == "top"


def test_actions_respect_speed_limits():
    em = _one(BOX)
    ex = Expert(em, "box", seed=1)
    prev = em.state()
    while not ex.done:
        a = ex.act()
        assert np.all(np.abs(a - prev) <= ROBOT.max_speed * ROBOT.control_period + 1e-9)
        assert np.all(a >= ROBOT.lower) and np.all(a <= ROBOT.upper)
        prev = a
        em.step(a)
    assert 70 <= ex.t <= 90


def test_held_object_stays_awake():
    # The held object is in the awake arm's island (sleeping would freeze a slow slip during the hold test).
    em = _one(BOX)
    res = run_episode(em, "box", seed=0, hold_seconds=1.0)
    assert res.success, res.reason
    assert em.data.tree_asleep[em.model.body_treeid[em.model.body("obj/box").id]] < 0


_KNOWN_WEAK: dict[str, str] = {}  # family -> reason, for families the expert cannot grasp yet (none now)


@pytest.mark.parametrize("family", [pytest.param(f, marks=pytest.mark.xfail(reason=_KNOWN_WEAK[f], strict=False))
                                    if f in _KNOWN_WEAK else f for f in SHAPE_FAMILIES])
def test_expert_grasps_one_object_per_family(family):
    # The planner's own grasp, without the look-ahead's alternatives to cover for it.
    scene = FAMILY_SCENES[family]
    res = run_episode(Emulator(scene), scene.target, seed=0, hold_seconds=2.0, lookahead=False)
    assert res.success, f"{scene.target}: {res.reason}"
    assert res.actions.shape == (res.steps, 13) and res.steps <= 100


def test_expert_grasps_large_ball():
    scene = library_object_at("brown_tennis_ball_01", *FAMILY_POSES[4])
    assert run_episode(Emulator(scene), scene.target, seed=0, hold_seconds=2.0, lookahead=False).success


@pytest.mark.slow
@pytest.mark.parametrize("family", ["can", "box", "sphere"])
def test_expert_full_hold_and_place(family):
    scene = FAMILY_SCENES[family]
    em = Emulator(scene)
    res = run_episode(em, scene.target, seed=1, hold_seconds=20.0)
    assert res.success, res.reason
    for a in plan_place(em):
        em.step(a)
    gt = em.ground_truth()[scene.target]
    assert not gt.in_hand and carried_off(gt.position, gt.left_table), gt
    assert em.state()[:7] == pytest.approx(np.array(ROBOT.home)[:7], abs=0.05)


def test_a_knocked_object_is_not_carried_off_however_far_it_rolls_within_reach():
    em = _one(BOTTLE)
    pos, quat = em.object_pose(BOTTLE.name)
    em.set_object_pose(BOTTLE.name, [pos[0], WORKSPACE_Y[1] + 0.05, pos[2]], quat)  # rolled 20 cm, to the edge
    gt = em.ground_truth()[BOTTLE.name]
    assert gt.on_table and not carried_off(gt.position, gt.left_table)


def test_tall_box_near_the_base_is_grasped_from_the_top():
    # Seen from the base the arm cannot fold enough to hold the palm vertical 10 cm in front of this 14-cm tissue
    # box at x = 0.5; further out it can, and the box is grasped from the side as usual.
    near = library_object_at("red_tissue_box_01", 0.5, 0.0, 3.053)
    assert plan_grasp(Emulator(near), near.target).kind == "top"
    far = library_object_at("red_tissue_box_01", 0.64, 0.0, 3.053)
    assert plan_grasp(Emulator(far), far.target).kind == "side"


def test_tall_box_top_fallback_is_kept_while_replanning():
    scene = library_object_at("red_tissue_box_01", 0.5, 0.0, 3.053)
    em = Emulator(scene)
    first = plan_grasp(em, scene.target)
    assert plan_grasp(em, scene.target, previous=first, check_reach=False).kind == "top"


@pytest.mark.parametrize("size", [(0.113, 0.079, 0.081), (0.126, 0.077, 0.093), (0.1, 0.05, 0.06)])
def test_top_grasp_thumb_lands_behind_wide_boxes(size):
    # The pre-flexed thumb's tip (hand x ~ X0 + DX * flexion) must land behind the object's back side by its
    # radius (~1 cm) and some margin, or it comes down on the object's top edge and tips it over (7.5-7.9 cm
    # boxes did).
    em = _one(obj("box", BoxShape(size=size), 0.5, 0.0, mass=0.2, category="box"))
    plan = plan_grasp(em, "box")
    assert plan.kind == "top"
    fingers = plan.rotation[:, 0]
    lo, hi = em.object_extents("box")
    back = (lo + hi) / 2 @ fingers - (hi - lo) / 2 @ np.abs(fingers)  # the box is axis-aligned
    tip = plan.position @ fingers + _THUMB_TIP_X0 + _THUMB_TIP_DX * plan.preshape[1]
    assert back - tip >= 0.015, (plan.preshape[1], back, tip)


def test_strategy_forces_the_kind_and_takes_lower_ranked_directions():
    em = _one(BOTTLE)
    assert plan_grasp(em, "bottle", strategy=GraspStrategy(kind="top")).kind == "top"
    first = plan_grasp(em, "bottle")
    second = plan_grasp(em, "bottle", strategy=GraspStrategy(rank=1))
    assert second.kind == "side" and first.rotation[:, 2] @ second.rotation[:, 2] < 0.999
    wide = _one(obj("box", BoxShape(size=(0.2, 0.15, 0.05)), 0.55, 0.0, mass=0.2, category="box"))
    with pytest.raises(ValueError, match="no side grasp fits"):
        plan_grasp(wide, "box", strategy=GraspStrategy(kind="side"))


def test_lookahead_finds_a_grasp_where_the_planners_own_fails():
    # Unseen-objects scene 197: a chips bag in clutter whose planned side grasp is re-planned as a top grasp once
    # the palm has pushed it flat, and fails; tried first in a copy of the world, a forced side grasp lifts it.
    from sim_robot.splits import generate

    scene = generate("unseen-objects", 198)[197]
    assert not run_episode(Emulator(scene), scene.target, 197, hold_seconds=2.0, lookahead=False).success, \
        "precondition: the planner's own grasp fails in this scene"
    em = Emulator(scene)
    res = run_episode(em, scene.target, 197, hold_seconds=2.0)
    assert res.success, res.reason
    assert res.extra["strategy"] != GraspStrategy()


@pytest.mark.parametrize("carried", [True, False])
def test_after_closing_on_nothing_the_expert_opens_and_grasps_again(carried):
    from sim_robot.spec import CLOSED_ON_NOTHING
    from sim_robot.recorder import GraspOffset
    from sim_robot.success import hold_test

    outcomes = {}
    for retries in (0, 1):
        em = _one(BOX)
        assert em.finger_closure() < 0.1, "the hand starts open"
        expert = Expert(em, BOX.name, seed=1, retries=retries)
        # The executed grasp site 3.5 cm beside the expert's: carried into the grasp, the hand closes beside the box.
        offset = GraspOffset(em, np.array([0.0, 0.035, 0.0]), carried=carried)
        closure = []
        while not expert.done:
            phase = expert.phase
            a = expert.act()
            em.step(offset.executed(a, phase))
            closure.append(em.finger_closure())
        outcomes[retries] = (hold_test(em, BOX.name, a, seconds=1.0)[0], expert.retried, len(closure), max(closure))
    if carried:
        assert outcomes[0][0] is False and outcomes[0][3] >= CLOSED_ON_NOTHING, "closed on nothing"
        ok, retried, steps, _ = outcomes[1]
        assert ok and retried == 1 and steps < 200, "one retry lifts it, inside an evaluation attempt's 200 steps"
    else:  # corrected on the way down: no miss, so nothing to retry
        assert outcomes[0][:3] == outcomes[1][:3] and outcomes[1][0] and outcomes[1][1] == 0


def test_taking_over_goes_on_from_the_phase_the_hand_is_in():
    from sim_robot.expert import GraspPlan, _rot_from_xz, takeover_phases

    top = GraspPlan(kind="top", hover=np.array([0.4, 0, 0.35]), position=np.array([0.4, 0, 0.1]),
                    rotation=_rot_from_xz(np.array([1.0, 0, 0]), np.array([0, 0, -1.0])),
                    standoff=np.array([0.4, 0, 0.2]))

    def names(site, closure=0.0):
        return [name for name, _ in takeover_phases(top, np.array(site), closure)]

    assert names([0.3, 0.1, 0.3]) == ["approach", "descend", "close", "lift"]  # not yet over the object
    assert names([0.41, 0.01, 0.15]) == ["descend", "close", "lift"]  # on its way down, near the grasp
    assert names([0.46, 0.0, 0.15]) == ["approach", "descend", "close", "lift"]  # down, but 6 cm beside: rise
    assert names([0.405, 0.0, 0.1], closure=0.8) == ["close", "lift"]  # closing at the grasp
    assert names([0.44, 0.0, 0.1], closure=0.95) == ["reopen", "approach", "descend", "close", "lift"]
    descend = dict(takeover_phases(top, np.array([0.4, 0.0, 0.13]), 0.0))["descend"]
    assert descend < dict(takeover_phases(top, np.array([0.4, 0.0, 0.19]), 0.0))["descend"], "nearer: shorter"


def test_the_expert_takes_over_a_hand_left_beside_the_object_and_grasps():
    from sim_robot.recorder import GraspOffset
    from sim_robot.success import hold_test

    em = _one(BOX)
    # Another policy's 38 steps: the expert's own motion with its grasp pushed 4 cm aside (carried).
    lead = Expert(em, BOX.name, seed=1, lookahead=False)
    offset = GraspOffset(em, np.array([0.0, 0.04, 0.0]), carried=True)
    for _ in range(38):
        phase = lead.phase
        em.step(offset.executed(lead.act(), phase))
    site = em.grasp_site_pose()[0]
    expert = Expert(em, BOX.name, seed=2, lookahead=False, takeover=True)
    assert np.linalg.norm(site[:2] - expert.plan.position[:2]) > 0.03, "the hand starts beside the grasp"
    assert expert.phase == "approach", "beside the object, the expert first rises to its standoff"
    prev = em.last_action()
    first = expert.act()
    assert np.abs(first - prev).max() <= ROBOT.max_speed.max() * ROBOT.control_period + 1e-9, "no jump"
    em.step(first)
    while not expert.done:
        a = expert.act()
        em.step(a)
    assert hold_test(em, BOX.name, a, seconds=1.0)[0]
