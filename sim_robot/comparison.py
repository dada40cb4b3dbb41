"""How sure a grasp success rate is, and whether two evaluations on the same episodes differ.

A rate over 100 episodes moves by several points between two checkpoints that grasp equally well (15-22 episodes
change outcome either way in the runs of docs/controller.md), so a figure needs its interval and a comparison
needs the episodes paired: both reports ran the same scenes with the same seeds, and only the episodes that one
side lifted and the other did not say anything about which is better (McNemar's exact test).
"""

from __future__ import annotations

import math
from typing import Any

Z_95 = 1.959964  # two-sided 95 % normal quantile


def wilson_interval(successes: int, n: int, z: float = Z_95) -> tuple[float, float]:
    """Wilson score interval of a binomial rate: unlike the normal approximation it stays inside [0, 1] and
    keeps its coverage near 0 % and 100 %, where grasp rates of good and bad checkpoints lie."""
    if n <= 0:
        return 0.0, 1.0
    p = successes / n
    denominator = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denominator
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denominator
    return max(0.0, centre - half), min(1.0, centre + half)


def mcnemar_exact_p(only_a: int, only_b: int) -> float:
    """Two-sided exact p-value that the discordant episodes split as evenly as a fair coin would."""
    n = only_a + only_b
    if n == 0:
        return 1.0
    k = min(only_a, only_b)
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2.0 ** n
    return min(1.0, 2.0 * tail)


def _lifted_within(row: dict[str, Any], attempt: int) -> bool:
    return bool(row["success"]) and int(row["attempts"]) <= attempt


def compare_reports(a: dict[str, Any], b: dict[str, Any], attempt: int = 1) -> dict[str, Any]:
    """Pair the episodes of two `dexgrasp eval grasp` reports and compare success within `attempt` attempts.
    Raises ValueError when the reports did not run the same episodes (scene ids and seed must match)."""
    if attempt < 1:
        raise ValueError(f"attempt {attempt} must be ≥ 1")
    for name, report in (("first", a), ("second", b)):
        if int(report.get("attempts", 0)) < attempt:
            raise ValueError(f"the {name} report ran {report.get('attempts')} attempt(s) per episode, "
                             f"fewer than the {attempt} compared")
    if a.get("seed") != b.get("seed"):
        raise ValueError(f"the reports ran different seeds ({a.get('seed')} and {b.get('seed')}): "
                         "their episodes are not the same")
    rows_a = {(r["index"], r["scene_id"]): r for r in a["per_episode"]}
    rows_b = {(r["index"], r["scene_id"]): r for r in b["per_episode"]}
    shared = sorted(rows_a.keys() & rows_b.keys())
    if not shared:
        raise ValueError("the reports share no episode (same split, scenes and seed are needed)")
    lifted_a = [_lifted_within(rows_a[k], attempt) for k in shared]
    lifted_b = [_lifted_within(rows_b[k], attempt) for k in shared]
    only_a = sum(x and not y for x, y in zip(lifted_a, lifted_b))
    only_b = sum(y and not x for x, y in zip(lifted_a, lifted_b))
    n = len(shared)

    def side(lifted: list[bool]) -> dict[str, Any]:
        k = sum(lifted)
        return {"successes": k, "rate": k / n, "ci95": [round(v, 4) for v in wilson_interval(k, n)]}

    return {"attempt": attempt, "episodes": n, "unpaired": len(rows_a) + len(rows_b) - 2 * n,
            "first": side(lifted_a), "second": side(lifted_b), "only_first": only_a, "only_second": only_b,
            "p_value": round(mcnemar_exact_p(only_a, only_b), 4)}
