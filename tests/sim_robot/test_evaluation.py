import json
import re

import numpy as np
import pytest

from sim_robot.evaluation import Policy, aggregate, evaluate_grasp, register_policy
from sim_test_scenes import BOX, alone

HOLD = 1.0  # [s] short hold keeps the tests fast; the metric code path is the paper's

SCENES = [alone(BOX)]

HANDMADE = [{
    "id": "handmade-red-box",
    "split": "custom",
    "background": "black_mouse_pad",
    "objects": [{
        "name": "red_box", "category": "box", "shape": {"family": "box", "size": [0.05, 0.09, 0.07]},
        "color": [0.85, 0.12, 0.1, 1.0], "color_name": "red", "mass": 0.15, "pose": {"x": 0.48, "y": -0.05},
    }],
    "target": "red_box",
}]


def _check_structure(result, episodes, attempts):
    json.dumps(result)  # JSON-able
    assert len(result["per_episode"]) == episodes
    for row in result["per_episode"]:
        assert {"scene_id", "condition", "target", "success", "attempts", "sim_time_s", "wall_time_s"} <= set(row)
        assert 1 <= row["attempts"] <= attempts
    agg = result["aggregated"]
    assert agg["episodes"] == episodes and set(agg["success_at"]) == {str(k) for k in range(1, attempts + 1)}
    assert agg["success_rate"] == agg["success_at"][str(attempts)]
    assert sum(c["episodes"] for c in agg["per_condition"].values()) == episodes


def test_expert_succeeds_first_try():
    result = evaluate_grasp("expert", scenes=SCENES, hold_seconds=HOLD)
    _check_structure(result, 1, 3)
    row = result["per_episode"][0]
    assert row["success"] and row["attempts"] == 1 and row["sim_time_s"] >= HOLD, row
    assert result["aggregated"]["success_at"] == {"1": 1.0, "2": 1.0, "3": 1.0}
    # A low box is grasped from the top, and the results say so per kind.
    assert row["expert_grasp"] == "top" and result["aggregated"]["per_expert_grasp"]["top"]["successes"] == 1
    # The attempt's approach: the palm's grasp site reached the object, fingers closed on it.
    (approach,) = row["approaches"]
    assert approach["closest_m"] < 0.06 and approach["hand_parts_touching"] >= 2, approach
    assert approach["fingers_closed"] >= 0.5, approach
    assert "failed_attempts" not in result["aggregated"]
    lifting = result["aggregated"]["lifting_attempts"]
    assert lifting["count"] == 1 and lifting["beside_m_p50"] < 0.03 and abs(lifting["above_m_p50"]) < 0.06, lifting


def test_doing_nothing_fails_every_attempt():
    result = evaluate_grasp("hold-still", scenes=SCENES * 2, attempts=2, max_steps=5, hold_seconds=HOLD)
    _check_structure(result, 2, 2)
    assert all(not r["success"] and r["attempts"] == 2 and len(r["reasons"]) == 2 for r in result["per_episode"])
    assert result["aggregated"]["success_rate"] == 0.0
    # Why they failed: the hand stayed at home, open, far from the box.
    failed = result["aggregated"]["failed_attempts"]
    assert failed["count"] == 4 and failed["touched_target"] == 0.0 and failed["fingers_closed"] == 0.0
    assert failed["closest_m_p50"] > 0.15, failed
    # The home pose is well above the box: its height and its horizontal distance make up the distance.
    assert failed["above_m_p50"] > 0.1 and "lifting_attempts" not in result["aggregated"], failed
    assert np.hypot(failed["beside_m_p50"], failed["above_m_p50"]) == pytest.approx(failed["closest_m_p50"], abs=2e-3)


class _Counting(Policy):
    """Reports what it was shown, so the test sees what the evaluator rendered."""

    observes = frozenset({"head", "mask"})
    seen: list = []

    def reset(self, emulator, target):
        self._q = emulator.state()

    def act(self, obs):
        _Counting.seen.append((obs.head is not None, obs.wrist is not None, obs.mask is not None))
        return self._q


def test_policy_interface_renders_only_what_is_observed():
    register_policy("counting", lambda seed: _Counting())
    _Counting.seen.clear()
    evaluate_grasp("counting", scenes=SCENES, attempts=1, max_steps=3, hold_seconds=HOLD, resolution=(32, 24))
    assert _Counting.seen == [(True, False, True)] * 3


class _CloseThenOpen(Policy):
    """Closes the hand where it is (beside nothing), then opens it again: a retry that never reaches the box."""

    observes = frozenset()

    def reset(self, emulator, target):
        from sim_robot.expert import CLOSED, OPEN
        from sim_robot.spec import ROBOT

        self._closed, self._open, self._t = emulator.state(), emulator.state(), 0
        self._closed[ROBOT.hand_slice], self._open[ROBOT.hand_slice] = CLOSED, OPEN

    def act(self, obs):
        self._t += 1
        return self._closed if self._t <= 30 else self._open


def test_a_hand_that_closed_on_nothing_and_opened_again_is_counted():
    register_policy("close-then-open", lambda seed: _CloseThenOpen())
    result = evaluate_grasp("close-then-open", scenes=SCENES, attempts=2, max_steps=60, hold_seconds=HOLD)
    approaches = result["per_episode"][0]["approaches"]
    assert [(a["closed_on_nothing"], a["reopened"]) for a in approaches] == [(True, True)] * 2, approaches
    assert result["aggregated"]["closed_on_nothing"] == {"count": 2, "reopened": 2, "lifted_after": 0}
    expert = evaluate_grasp("expert", scenes=SCENES, hold_seconds=HOLD)  # closes on the box: nothing to count
    assert "closed_on_nothing" not in expert["aggregated"]


def test_success_at_k():
    rows = [{"condition": "a", "success": True, "attempts": 1}, {"condition": "a", "success": True, "attempts": 3},
            {"condition": "b", "success": False, "attempts": 3}, {"condition": "b", "success": True, "attempts": 2}]
    agg = aggregate(rows, 3)
    assert agg["success_at"] == {"1": 0.25, "2": 0.5, "3": 0.75}
    assert agg["per_condition"]["b"]["success_at"] == {"1": 0.0, "2": 0.5, "3": 0.5}


def test_unknown_policy():
    with pytest.raises(ValueError, match="unknown policy"):
        evaluate_grasp("nope", scenes=SCENES)


def test_cli_eval_with_scene_file(tmp_path, capsys):
    from services.cli.main import build_parser

    scene_file = tmp_path / "scenes.json"
    scene_file.write_text(json.dumps(HANDMADE))
    parser = build_parser()
    out = tmp_path / "results.json"
    args = parser.parse_args(["eval", "grasp", "--policy", "expert", "--scenes", str(scene_file), "--seed", "0",
                              "--out", str(out), "--attempts", "2", "--hold", str(HOLD)])
    assert args.func(args) == 0
    result = json.loads(out.read_text())
    _check_structure(result, 1, 2)
    row = result["per_episode"][0]
    assert row["scene_id"] == "handmade-red-box" and row["condition"] == "background:black_mouse_pad"
    assert row["target"] == "red_box"
    assert "wrote" in capsys.readouterr().out


def test_cli_eval_says_why_attempts_failed(tmp_path, capsys):
    from services.cli.main import build_parser

    scene_file = tmp_path / "scenes.json"
    scene_file.write_text(json.dumps(HANDMADE))
    args = build_parser().parse_args(["eval", "grasp", "--policy", "hold-still", "--scenes", str(scene_file),
                                      "--out", str(tmp_path / "r.json"), "--attempts", "1", "--max-steps", "3",
                                      "--hold", str(HOLD)])
    assert args.func(args) == 0
    printed = capsys.readouterr().out
    assert "0/1 episodes succeeded" in printed and "failed attempts: 1," in printed
    assert "0% touched it, 0% closed the fingers" in printed
    assert re.search(r"\(median; \d+\.\d cm beside it, \d+\.\d cm above\)", printed), printed
    assert "by the expert's grasp: top 0/1  @1 0.0%" in printed


def test_cli_collect_parses(tmp_path):
    from services.cli.main import build_parser

    parser = build_parser()
    args = parser.parse_args(["collect", "--episodes", "3", "--split", "train", "--out", str(tmp_path / "d"),
                              "--workers", "2", "--resolution", "320x240"])
    assert (args.episodes, args.split, args.workers, args.resolution, args.seed) == (3, "train", 2, "320x240", 0)
    with pytest.raises(SystemExit):
        parser.parse_args(["collect", "--episodes", "3", "--split", "nope", "--out", "x"])


@pytest.mark.parametrize("extra, message", [(["--takeover-steps", "15-45"], "must look like 15:45"),
                                            (["--resolution", "64x48"], "expects (320, 240) frames")])
def test_cli_collect_refuses_a_takeover_it_cannot_record(tmp_path, extra, message):
    from dexgrasp_client.errors import InvalidArgument
    from services.cli.main import build_parser

    args = build_parser().parse_args(["collect", "--episodes", "1", "--split", "train", "--out", str(tmp_path / "d"),
                                      "--resolution", "320x240", "--takeover", "shipped", *extra])
    with pytest.raises(InvalidArgument, match=re.escape(message)):
        args.func(args)
    assert not (tmp_path / "d").exists(), "nothing recorded"
