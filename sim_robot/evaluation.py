"""Grasp evaluation under the paper's protocol: success@1/@2/@3 per condition (paper §5.1, Table 1).

Each episode is one scene with one named target. An attempt runs the policy until it says it is done, the
target has been lifted for a moment, or a step limit; then the paper's metric decides it (lowest point ≥ 10 cm
above the table, held 20 s of simulated time with the last action, `sim_robot.success`). A failed attempt resets
the robot (objects stay where they ended up, as on the real robot) and retries, up to `attempts` times.

Episodes of a worker advance in lockstep, one control step each per tick, so a learned policy can later batch
its inference across episodes. Policies plug in through the small `Policy` interface and `register_policy`;
the scripted expert is built in. Rendering happens only for what a policy says it observes.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from sim_robot.comparison import wilson_interval
from sim_robot.recorder import SceneSource, derive_seed
from sim_robot.spec import CLOSED_ON_NOTHING

if TYPE_CHECKING:
    from sim_robot.emulator import Emulator

DEFAULT_ATTEMPTS = 3  # the paper reports Ours@1, @2, @3
DEFAULT_MAX_STEPS = 200  # control steps per attempt (10 s at 20 Hz; a grasp takes about 6 s in the paper)
LIFT_SETTLE_STEPS = 10  # a policy without its own `done` ends an attempt after the target is up this long
DEFAULT_LOCKSTEP = 8  # episodes a worker advances together
OBSERVABLE = ("head", "wrist", "mask")


@dataclass(frozen=True)
class PolicyObservation:
    """What a policy sees at one control step; images only when the policy observes them."""

    state: np.ndarray  # (13,) measured joint values
    time: float  # simulated time since the attempt started [s]
    head: np.ndarray | None = None  # uint8 H x W x 3
    wrist: np.ndarray | None = None  # uint8 H x W x 3
    mask: np.ndarray | None = None  # bool H x W, ground-truth target mask in the head image


class Policy:
    """The interface a grasp policy implements. Subclass it (or duck-type the same members).

    `observes` names what `act` needs among "head", "wrist", "mask"; nothing else is rendered. `done` may be
    None (no opinion: the evaluator ends the attempt once the target is lifted) or a bool.
    """

    observes: frozenset[str] = frozenset()

    def reset(self, emulator: "Emulator", target: str) -> None:
        """Start an attempt on `target`; called after every robot reset, before the first `act`."""

    def act(self, observation: PolicyObservation) -> np.ndarray:
        raise NotImplementedError

    @property
    def done(self) -> bool | None:
        return None

    def report(self) -> dict[str, Any]:
        """Figures of the episode so far (JSON-able) for its result row, e.g. a tracker's mask IoU."""
        return {}

    def close(self) -> None:
        """The episode is over: release what the policy holds (e.g. a remote tracking session)."""


class ExpertPolicy(Policy):
    """The privileged scripted expert (reads the emulator directly, so it observes no images)."""

    def __init__(self, seed: int = 0) -> None:
        self.seed = seed
        self._attempt = 0
        self._expert: Any = None

    def reset(self, emulator: "Emulator", target: str) -> None:
        from sim_robot.expert import Expert

        # A fresh noise draw per attempt, else a retry on an unchanged scene repeats the same failure.
        self._expert = Expert(emulator, target, seed=derive_seed(self.seed, self._attempt))
        self._attempt += 1

    def act(self, observation: PolicyObservation) -> np.ndarray:
        return self._expert.act(observation)

    @property
    def done(self) -> bool:
        return bool(self._expert is not None and self._expert.done)


class HoldStillPolicy(Policy):
    """Keeps the robot where it is: a baseline that must score zero (and a test fixture)."""

    def reset(self, emulator: "Emulator", target: str) -> None:
        self._hold = emulator.state()

    def act(self, observation: PolicyObservation) -> np.ndarray:
        return self._hold


def observe(emulator: "Emulator", policy: Policy, target: str, started_at: float) -> PolicyObservation:
    """This control step's observation for `policy`, rendering only what it observes."""
    want = policy.observes
    return PolicyObservation(
        state=emulator.state(), time=emulator.sim_time - started_at,
        head=emulator.render("head") if "head" in want else None,
        wrist=emulator.render("wrist") if "wrist" in want else None,
        mask=emulator.object_mask(target, "head") if "mask" in want else None,
    )


PolicyFactory = Callable[[int], Policy]  # seed -> a policy for one episode
POLICIES: dict[str, PolicyFactory] = {"expert": ExpertPolicy, "hold-still": lambda seed: HoldStillPolicy()}


def register_policy(name: str, factory: PolicyFactory) -> None:
    """Make `name` usable as `evaluate_grasp(policy=name)` and `dexgrasp eval grasp --policy name`.

    Register at import time of the module that defines the policy: spawned workers resolve names afresh.
    """
    POLICIES[name] = factory


def _factory(policy: str | PolicyFactory) -> PolicyFactory:
    if callable(policy):
        return policy
    try:
        return POLICIES[policy]
    except KeyError:
        raise ValueError(f"unknown policy {policy!r}; available: {sorted(POLICIES)}") from None


def condition_of(scene: Any) -> str:
    """The evaluation condition a scene tests: its unseen background or lighting, else its split."""
    from sim_robot.backgrounds import TRAIN_BACKGROUND
    from sim_robot.lighting import TRAIN_LIGHTING

    background = getattr(scene, "background", TRAIN_BACKGROUND)
    lighting = getattr(scene, "lighting", TRAIN_LIGHTING)
    if background != TRAIN_BACKGROUND:
        return f"background:{background}"
    if lighting != TRAIN_LIGHTING:
        return f"lighting:{lighting}"
    return str(getattr(scene, "split", "custom"))


# ------------------------------------------------------------------------------------------- one episode
@dataclass(frozen=True)
class EvalSettings:
    attempts: int = DEFAULT_ATTEMPTS
    max_steps: int = DEFAULT_MAX_STEPS
    hold_seconds: float | None = None  # None: the paper's 20 s
    resolution: tuple[int, int] | None = None  # camera size for observing policies; None: the spec's


REOPENED_BELOW = 0.5  # finger closure under which a hand that had closed on nothing counts as opened again


class _Approach:
    """How near an attempt's hand came to its target: why a failed attempt failed (the hand stopped short,
    closed beside the object, or touched it and did not lift it), and whether a hand that closed on nothing
    opened again to retry within the attempt."""

    def __init__(self) -> None:
        self.closest_m = float("inf")
        self.offset = np.zeros(3)  # grasp site minus the target's centre, world frame, at the closest
        self.parts_touching = 0
        self.closure = 0.0
        self.closed_on_nothing = False
        self.reopened = False

    def update(self, emulator: "Emulator", target: str) -> None:
        site, _ = emulator.grasp_site_pose()
        centre, _ = emulator.object_pose(target)
        distance = float(np.linalg.norm(site - centre))
        if distance < self.closest_m:
            self.closest_m, self.offset = distance, site - centre
        self.parts_touching = max(self.parts_touching, len(emulator.hand_touching(target)))
        closure = emulator.finger_closure()
        self.closure = max(self.closure, closure)
        self.reopened |= self.closed_on_nothing and closure < REOPENED_BELOW
        self.closed_on_nothing |= closure >= CLOSED_ON_NOTHING

    def summary(self) -> dict[str, Any]:
        return {"closest_m": round(self.closest_m, 4), "offset_at_closest_m": np.round(self.offset, 4).tolist(),
                "hand_parts_touching": self.parts_touching, "fingers_closed": round(self.closure, 3),
                "closed_on_nothing": self.closed_on_nothing, "reopened": self.reopened}


def lifted(emulator: "Emulator", target: str) -> bool:
    """Whether the target is off the table and up by the success test's lift height."""
    from sim_robot.success import LIFT_HEIGHT

    truth = emulator.ground_truth()[target]
    return truth.bottom_height >= LIFT_HEIGHT and not truth.on_table


def expert_grasp(emulator: "Emulator", target: str) -> str:
    """How the scripted expert would grasp the target as the episode starts ("top" or "side"; "none" when no
    grasp fits): a learnt policy's misses differ by kind, and the demonstrations hold the kinds in their own
    shares (each episode's `grasp` in the dataset manifest)."""
    from sim_robot.expert import plan_grasp

    try:
        return plan_grasp(emulator, target).kind
    except ValueError:
        return "none"


class _EpisodeRun:
    """One episode's emulator, policy and attempt bookkeeping inside a lockstep group."""

    def __init__(self, index: int, attempt: Any, factory: PolicyFactory, settings: EvalSettings) -> None:
        from sim_robot.emulator import Emulator

        t0 = time.perf_counter()
        self.index, self.spec, self.settings = index, attempt, settings
        sizes = None if settings.resolution is None else {"head": settings.resolution, "wrist": settings.resolution}
        self.em = Emulator(attempt.scene, camera_sizes=sizes, seed=attempt.seed)
        self.expert_grasp = expert_grasp(self.em, attempt.target)
        self.policy = factory(attempt.seed)
        unknown = set(self.policy.observes) - set(OBSERVABLE)
        if unknown:
            raise ValueError(f"policy observes {sorted(unknown)}; observable: {OBSERVABLE}")
        self.attempts_made = 0
        self.sim_time = 0.0
        self.success = False
        self.finished = False
        self.reasons: list[str] = []
        self.approaches: list[dict[str, Any]] = []
        self._start_attempt()
        self.wall_s = time.perf_counter() - t0

    def _start_attempt(self) -> None:
        self.attempts_made += 1
        self.steps = 0
        self.started_at = self.em.sim_time  # the emulator's clock runs on across robot resets
        self.lifted_for = 0
        self.last_action = self.em.state()
        self.approach = _Approach()
        self.policy.reset(self.em, self.spec.target)

    def tick(self) -> None:
        """One control step of the current attempt; ends and judges the attempt when it is over."""
        t0 = time.perf_counter()
        action = np.asarray(self.policy.act(observe(self.em, self.policy, self.spec.target, self.started_at)),
                            dtype=np.float64)
        self.em.step(action)
        self.last_action = action
        self.steps += 1
        self.approach.update(self.em, self.spec.target)
        done = self.policy.done
        if done is None:
            self.lifted_for = self.lifted_for + 1 if lifted(self.em, self.spec.target) else 0
            done = self.lifted_for >= LIFT_SETTLE_STEPS
        if done or self.steps >= self.settings.max_steps:
            self._judge()
        self.wall_s += time.perf_counter() - t0

    def _judge(self) -> None:
        from sim_robot.success import HOLD_SECONDS, hold_test

        hold = HOLD_SECONDS if self.settings.hold_seconds is None else self.settings.hold_seconds
        ok, reason = hold_test(self.em, self.spec.target, self.last_action, seconds=hold)
        self.sim_time += self.em.sim_time - self.started_at
        self.reasons.append(reason)
        self.approaches.append(self.approach.summary())
        if ok or self.attempts_made >= self.settings.attempts:
            self.success, self.finished = ok, True
            self.policy.close()
            self.em.close()
            return
        # A retry faces the scene as the failed attempt left it (objects at rest where they ended up).
        self.em.reset_robot(derive_seed(self.spec.seed, self.attempts_made))
        self._start_attempt()

    def result(self) -> dict[str, Any]:
        scene = self.spec.scene
        return {
            "index": self.index,
            "scene_id": str(getattr(scene, "id", self.index)),
            "split": str(getattr(scene, "split", "custom")),
            "condition": condition_of(scene),
            "background": getattr(scene, "background", None),
            "lighting": getattr(scene, "lighting", None),
            "target": self.spec.target,
            "expert_grasp": self.expert_grasp,
            "success": bool(self.success),
            "attempts": self.attempts_made,
            "reasons": list(self.reasons),
            "approaches": list(self.approaches),
            "sim_time_s": round(self.sim_time, 3),
            "wall_time_s": round(self.wall_s, 3),
            **({"policy": extra} if (extra := self.policy.report()) else {}),
        }


def _run_group(indices: Sequence[int], attempts: Sequence[Any], policy: str | PolicyFactory,
               settings: EvalSettings, lockstep: int) -> list[dict[str, Any]]:
    os.environ.setdefault("MUJOCO_GL", "egl")
    factory = _factory(policy)
    results = []
    for start in range(0, len(indices), lockstep):
        runs = [_EpisodeRun(i, a, factory, settings)
                for i, a in zip(indices[start:start + lockstep], attempts[start:start + lockstep])]
        active = list(runs)
        while active:
            for run in active:
                run.tick()
            active = [r for r in active if not r.finished]
        results.extend(r.result() for r in runs)
    return results


def _run_group_job(job: tuple) -> list[dict[str, Any]]:
    return _run_group(*job)


# ------------------------------------------------------------------------------------------------ aggregate
def _rates(rows: list[dict[str, Any]], attempts: int) -> dict[str, Any]:
    n = len(rows)
    lifted = {str(k): sum(r["success"] and r["attempts"] <= k for r in rows) for k in range(1, attempts + 1)}
    at = {k: (c / n if n else 0.0) for k, c in lifted.items()}
    out = {"episodes": n, "successes": sum(r["success"] for r in rows),
           "success_rate": at[str(attempts)] if n else 0.0, "success_at": at,
           "success_at_ci95": {k: [round(v, 4) for v in wilson_interval(c, n)] for k, c in lifted.items()},
           "mean_attempts": (sum(r["attempts"] for r in rows) / n) if n else 0.0}
    reported: dict[str, list[float]] = {}  # policies' own per-episode figures, averaged
    for r in rows:
        for k, v in r.get("policy", {}).items():
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                reported.setdefault(k, []).append(float(v))
    if reported:
        out["policy_mean"] = {k: round(float(np.mean(v)), 4) for k, v in sorted(reported.items())}
    failed = [a for r in rows for a in r.get("approaches", [])[:r["attempts"] - r["success"]]]
    if failed:
        out["failed_attempts"] = {
            "count": len(failed), **_closest_medians(failed),
            "touched_target": round(float(np.mean([a["hand_parts_touching"] > 0 for a in failed])), 3),
            "fingers_closed": round(float(np.mean([a["fingers_closed"] >= 0.5 for a in failed])), 3),
        }
    lifting = [r["approaches"][r["attempts"] - 1] for r in rows
               if r["success"] and len(r.get("approaches", [])) >= r["attempts"]]
    if lifting:
        out["lifting_attempts"] = {"count": len(lifting), **_closest_medians(lifting)}
    # Attempts whose hand closed on nothing, opened again and (or not) lifted the target in the same attempt.
    tried = [(a, k == r["attempts"] - 1 and r["success"]) for r in rows
             for k, a in enumerate(r.get("approaches", [])) if a.get("closed_on_nothing")]
    if tried:
        out["closed_on_nothing"] = {"count": len(tried), "reopened": sum(a["reopened"] for a, _ in tried),
                                    "lifted_after": sum(a["reopened"] and ok for a, ok in tried)}
    return out


def _closest_medians(approaches: list[dict[str, Any]]) -> dict[str, float]:
    """Medians of how near the hand came: in all, beside the target (horizontally) and above its centre — a
    hand that closed too high and one that closed beside the object fail alike but want different cures."""
    offsets = np.array([a["offset_at_closest_m"] for a in approaches], dtype=np.float64).reshape(-1, 3)
    return {"closest_m_p50": round(float(np.median([a["closest_m"] for a in approaches])), 4),
            "beside_m_p50": round(float(np.median(np.linalg.norm(offsets[:, :2], axis=1))), 4),
            "above_m_p50": round(float(np.median(offsets[:, 2])), 4)}


def aggregate(per_episode: list[dict[str, Any]], attempts: int) -> dict[str, Any]:
    """Overall and per-condition success rates; success_at[k] counts successes within k attempts."""
    conditions: dict[str, list[dict[str, Any]]] = {}
    for row in per_episode:
        conditions.setdefault(row["condition"], []).append(row)
    out = _rates(per_episode, attempts)
    out["per_condition"] = {c: _rates(rows, attempts) for c, rows in sorted(conditions.items())}
    kinds: dict[str, list[dict[str, Any]]] = {}
    for row in per_episode:
        if "expert_grasp" in row:  # results written before the field existed lack it
            kinds.setdefault(row["expert_grasp"], []).append(row)
    if kinds:
        out["per_expert_grasp"] = {k: _rates(rows, attempts) for k, rows in sorted(kinds.items())}
    return out


def evaluate_grasp(
    policy: str | PolicyFactory = "expert",
    split: str | None = None,
    scenes: Sequence[Any] | None = None,
    episodes: int | None = None,
    seed: int = 0,
    workers: int = 1,
    *,
    attempts: int = DEFAULT_ATTEMPTS,
    max_steps: int = DEFAULT_MAX_STEPS,
    hold_seconds: float | None = None,
    resolution: tuple[int, int] | None = None,
    lockstep: int = DEFAULT_LOCKSTEP,
) -> dict[str, Any]:
    """Evaluate a grasp policy on `episodes` scenes of `split` (or on `scenes`, cycled); JSON-able results.

    `policy` is a registered name or a factory `seed -> Policy` (picklable when `workers > 1`).
    """
    if attempts < 1:
        raise ValueError(f"attempts must be >= 1, got {attempts}")
    if workers < 1 or lockstep < 1 or max_steps < 1:
        raise ValueError(f"workers, lockstep and max_steps must be >= 1, got {workers}, {lockstep}, {max_steps}")
    _factory(policy)  # fail on an unknown name before any work starts
    source = SceneSource(split, seed, scenes)
    if episodes is None:
        if scenes is None:
            raise ValueError("episodes is required with a split")
        episodes = len(scenes)
    settings = EvalSettings(attempts=attempts, max_steps=max_steps, hold_seconds=hold_seconds,
                            resolution=None if resolution is None else (int(resolution[0]), int(resolution[1])))
    specs = [source.attempt(k) for k in range(episodes)]
    t0 = time.perf_counter()
    if workers == 1 or episodes <= 1:
        rows = _run_group(list(range(episodes)), specs, policy, settings, lockstep)
    else:
        # Interleaved shares balance the conditions (splits cycle through them scene by scene).
        shares = [list(range(w, episodes, workers)) for w in range(workers)]
        jobs = [(idx, [specs[i] for i in idx], policy, settings, lockstep) for idx in shares if idx]
        try:
            with ProcessPoolExecutor(len(jobs), mp_context=mp.get_context("spawn")) as pool:
                rows = [row for part in pool.map(_run_group_job, jobs) for row in part]
        except BrokenProcessPool as exc:  # a worker killed by a signal: say so rather than wait for it forever
            raise RuntimeError(f"an evaluation worker died ({exc}); its episodes have no result: run the "
                               "evaluation again (it is deterministic)") from exc
    rows.sort(key=lambda r: r["index"])
    policy_name = policy if isinstance(policy, str) else getattr(policy, "__name__", type(policy).__name__)
    return {
        "benchmark": "grasp",
        "policy": policy_name,
        "source": source.describe(),
        "seed": seed,
        "attempts": attempts,
        "max_steps": max_steps,
        "hold_seconds": settings.hold_seconds if settings.hold_seconds is not None else _hold_default(),
        "wall_time_s": round(time.perf_counter() - t0, 3),
        "aggregated": aggregate(rows, attempts),
        "per_episode": rows,
    }


def _hold_default() -> float:
    from sim_robot.success import HOLD_SECONDS

    return HOLD_SECONDS
