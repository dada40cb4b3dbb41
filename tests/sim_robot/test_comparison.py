"""Intervals of grasp rates and paired comparisons of two evaluations on the same episodes."""

import json

import pytest

from sim_robot.comparison import compare_reports, mcnemar_exact_p, wilson_interval


def test_wilson_interval_matches_the_textbook_values_and_stays_inside_zero_and_one():
    low, high = wilson_interval(72, 100)
    assert low == pytest.approx(0.6251, abs=1e-4) and high == pytest.approx(0.7986, abs=1e-4)
    low, high = wilson_interval(0, 20)
    assert low == 0.0 and high == pytest.approx(0.1611, abs=1e-3)  # a normal interval would be [0, 0]
    assert wilson_interval(20, 20)[1] == 1.0 and wilson_interval(20, 20)[0] > 0.8


def test_mcnemar_exact_counts_only_the_discordant_episodes():
    assert mcnemar_exact_p(0, 5) == pytest.approx(2 / 32)  # five of five one way: p = 2 · 0.5⁵
    assert mcnemar_exact_p(5, 5) == 1.0 and mcnemar_exact_p(0, 0) == 1.0
    assert mcnemar_exact_p(25, 3) < 1e-4
    assert mcnemar_exact_p(12, 17) == mcnemar_exact_p(17, 12) > 0.4


def _report(outcomes, seed=0, attempts=3):
    """outcomes: per episode, the attempt that lifted the target (0: none)."""
    return {"seed": seed, "attempts": attempts,
            "per_episode": [{"index": i, "scene_id": f"s-{i}", "success": k > 0, "attempts": k or attempts}
                            for i, k in enumerate(outcomes)]}


def test_a_comparison_pairs_episodes_and_counts_success_within_the_attempt():
    a = _report([1, 1, 2, 0, 1])
    b = _report([1, 0, 1, 1, 3])
    first = compare_reports(a, b, attempt=1)
    assert (first["first"]["successes"], first["second"]["successes"]) == (3, 3)
    assert (first["only_first"], first["only_second"]) == (2, 2) and first["p_value"] == 1.0
    third = compare_reports(a, b, attempt=3)
    assert (third["only_first"], third["only_second"]) == (1, 1)
    assert third["first"]["ci95"][0] < third["first"]["rate"] < third["first"]["ci95"][1]


def test_reports_of_other_episodes_are_refused_with_the_reason():
    with pytest.raises(ValueError, match="different seeds"):
        compare_reports(_report([1]), _report([1], seed=1))
    with pytest.raises(ValueError, match="fewer than the 2"):
        compare_reports(_report([1], attempts=1), _report([1]), attempt=2)
    other = _report([1])
    other["per_episode"][0]["scene_id"] = "elsewhere"
    with pytest.raises(ValueError, match="share no episode"):
        compare_reports(_report([1]), other)


def test_cli_compare_prints_both_rates_and_the_test(tmp_path, capsys):
    from services.cli.main import build_parser
    from dexgrasp_client.errors import InvalidArgument

    paths = []
    for name, outcomes in (("a", [1] * 9 + [0]), ("b", [0] * 9 + [1])):
        paths.append(tmp_path / f"{name}.json")
        paths[-1].write_text(json.dumps(_report(outcomes)))
    args = build_parser().parse_args(["eval", "compare", str(paths[0]), str(paths[1]), "--out",
                                      str(tmp_path / "c.json")])
    assert args.func(args) == 0
    printed = capsys.readouterr().out
    assert "9/10 = 90.0%" in printed and "1/10 = 10.0%" in printed and "by the first only 9" in printed
    assert json.loads((tmp_path / "c.json").read_text())["p_value"] < 0.05
    (tmp_path / "bad.json").write_text("{}")
    args = build_parser().parse_args(["eval", "compare", str(paths[0]), str(tmp_path / "bad.json")])
    with pytest.raises(InvalidArgument, match="cannot compare"):
        args.func(args)
