"""Demonstration collection: the scripted expert on a split's scenes, recorded into a dataset (paper §4.2).

Attempt k of a collection is fully determined by (split or scene list, seed, k): its scene, target and noise
seed are derived from them, never from what ran before, so a rerun with the same arguments skips the attempts
the manifest already accounts for (kept episodes and noted failures) and continues with the same sequence.
Results are committed strictly in attempt order, also with parallel workers, which keeps the dataset identical
to a serial run. Only successful demonstrations (the paper's 20-s hold) are kept, like the paper's inspected
demonstrations; failures are counted in the manifest.

This module imports the emulator lazily so that spawned workers can set up rendering before mujoco loads.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import sys
import time
from collections import deque
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sim_robot.dataset import DEFAULT_RESOLUTION, DatasetWriter, EpisodeData, write_episode

SCENE_BLOCK = 64  # scenes of a split generated at least at a time
EXPERT_NAME = "scripted-expert-v3"  # recorded in the manifest: a changed expert (or physics) must not extend old data
# Without its look-ahead the expert plans every grasp as scripted-expert-v2 did (its first choice, untried).
EXPERT_NAME_NO_LOOKAHEAD = f"{EXPERT_NAME}-no-lookahead"
MAX_WORKER_CRASHES = 3  # recording workers that may die (and be replaced) in one collection
MAX_FAILURE_RATIO = 1.0  # give up once failures exceed this times the episodes asked for (plus a margin)
MAX_POLICY_FAILURE_RATIO = 9.0  # the same for a policy driving whole attempts: one success in ten is still data
_FAILURE_MARGIN = 20


def derive_seed(*parts: int) -> int:
    """A 31-bit seed from integers; stable across platforms and Python versions (unlike hash())."""
    return int(np.random.SeedSequence([int(p) for p in parts]).generate_state(1)[0] & 0x7FFFFFFF)


def parse_resolution(text: str) -> tuple[int, int]:
    """'640x480' -> (640, 480)."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise ValueError(f"resolution must look like 640x480, got {text!r}") from None
    if w < 16 or h < 16:
        raise ValueError(f"resolution {text!r} is too small (at least 16x16)")
    return w, h


@dataclass(frozen=True)
class Attempt:
    index: int
    scene: Any
    target: str
    seed: int


class SceneSource:
    """Attempt k -> (scene, target, seed): deterministic, and cheap to evaluate for any k."""

    def __init__(self, split: str | None, seed: int, scenes: Sequence[Any] | None = None) -> None:
        if (split is None) == (scenes is None):
            raise ValueError("give either a split name or a list of scenes")
        if scenes is not None and not scenes:
            raise ValueError("the scene list is empty")
        self.split = split
        self.seed = seed
        self._scenes = list(scenes) if scenes is not None else None
        self._split_scenes: list[Any] = []

    def describe(self) -> dict[str, Any]:
        if self._scenes is not None:
            return {"scenes": [getattr(s, "id", str(i)) for i, s in enumerate(self._scenes)]}
        return {"split": self.split, "scene_order": "split index = attempt index"}

    def scene(self, k: int) -> Any:
        if self._scenes is not None:
            return self._scenes[k % len(self._scenes)]
        if k >= len(self._split_scenes):
            from sim_robot.splits import generate

            # generate() is prefix-stable (scene i depends on (split, seed, i) only), so attempt k gets the
            # split's scene k and the targets cycle through the object pool as the split intends. Growing
            # geometrically keeps regeneration cheap.
            self._split_scenes = generate(self.split, max(k + 1, 2 * len(self._split_scenes), SCENE_BLOCK),
                                          self.seed)
        return self._split_scenes[k]

    def attempt(self, k: int) -> Attempt:
        scene = self.scene(k)
        seed = derive_seed(self.seed, k, 1)
        target = getattr(scene, "target", None)
        if target is None:
            names = [o.name for o in scene.objects]
            if not names:
                raise ValueError(f"scene {getattr(scene, 'id', '?')!r} has no objects to grasp")
            target = names[np.random.default_rng(seed).integers(len(names))]
        return Attempt(index=k, scene=scene, target=target, seed=seed)


@dataclass
class CollectReport:
    path: str
    episodes: int  # kept demonstrations in the dataset now
    new_episodes: int
    failures: int  # failed attempts noted in the dataset now
    new_failures: int
    wall_s: float
    disk_bytes: int

    @property
    def demos_per_min(self) -> float:
        return 60.0 * self.new_episodes / self.wall_s if self.wall_s > 0 else 0.0


# ---------------------------------------------------------------------------------------------- one attempt
def _init_worker(render_threads: int | None = None) -> None:
    # Headless rendering; must happen before mujoco is imported in this process.
    os.environ.setdefault("MUJOCO_GL", "egl")
    if render_threads is not None:
        # llvmpipe (software OpenGL) starts one rasteriser thread per core in every process: with one worker per
        # core they only fight over the cores, and the per-frame thread hand-offs cost more than they save.
        os.environ.setdefault("LP_NUM_THREADS", str(render_threads))


# By default execution noise stays away from contact and the grasp; `noise_phases` may carry it into the descent,
# where the shipped checkpoint's failed grasps go astray (docs/controller.md).
NOISY_PHASES = ("transfer", "approach")
NOISE_CORRELATION = 0.8  # per control step: the perturbation drifts like a real tracking error, not white jitter


class ExecutionNoise:
    """Temporally correlated offsets [rad] added to the arm targets that are executed, not to those recorded.

    The expert commands from its own nominal path (it integrates its commands, not the measured state), so a
    perturbed step leaves the arm off that path and the expert's next targets bring it back: the recorded pairs
    (state off the path, the expert's target) show a learned policy how to recover from its own drift (the
    idea of DART, Laskey et al. 2017), which one clean demonstration per scene never shows.
    """

    def __init__(self, std: float, seed: int, phases: Sequence[str] = NOISY_PHASES) -> None:
        from sim_robot.spec import ROBOT

        self.std = float(std)
        self.phases = frozenset(phases)
        self.arm = ROBOT.arm_slice
        self.rng = np.random.default_rng(seed)
        self.offset = np.zeros(len(ROBOT.home))

    def executed(self, action: np.ndarray, phase: str) -> np.ndarray:
        from sim_robot.spec import ROBOT

        if self.std <= 0:
            return action
        c = NOISE_CORRELATION
        shape = self.offset[self.arm].shape
        fresh = self.rng.normal(size=shape) if phase in self.phases else np.zeros(shape)
        # Outside the noisy phases the offset decays rather than vanishing, so the executed target never jumps.
        self.offset[self.arm] = c * self.offset[self.arm] + self.std * np.sqrt(1 - c * c) * fresh
        return np.clip(action + self.offset, ROBOT.lower, ROBOT.upper)


# Where the shipped checkpoint's failed grasps close: 3-4 cm beside the object (docs/controller.md).
GRASP_OFFSET_RANGE = (0.025, 0.05)  # [m] horizontal offset of the executed grasp site
_OFFSET_RAMP = 1 / 6  # share of the offset put on or taken off per control step


class GraspOffset:
    """The executed grasp site pushed a few centimetres beside the expert's, from the approach on.

    Either `carried` into the grasp, so that the hand closes beside the object and the expert's retry
    (`Expert(retries=...)`) is recorded — how to try again after closing on nothing — or taken off during the
    descent, which records the expert's correction of a hand that comes down beside the object. As with
    `ExecutionNoise`, the recorded actions stay the expert's: only what the arm executes is moved.
    """

    def __init__(self, emulator: Any, offset: np.ndarray, carried: bool) -> None:
        from sim_robot.ik import ArmIK
        from sim_robot.spec import ROBOT

        self.em, self.offset, self.carried = emulator, np.asarray(offset, dtype=np.float64), bool(carried)
        self.arm, self.lower, self.upper = ROBOT.arm_slice, ROBOT.lower, ROBOT.upper
        self.ik = ArmIK(emulator.model, "grasp_site", [j.name for j in ROBOT.joints if j.group == "arm"])
        self.scale = 0.0
        self.spent = False  # the carried offset comes off for good once the first grasp is over

    @classmethod
    def draw(cls, emulator: Any, seed: int, share: float) -> "GraspOffset | None":
        """With probability `share`, an offset of random direction and size in GRASP_OFFSET_RANGE, carried into
        the grasp or corrected with equal odds; else None."""
        rng = np.random.default_rng(seed)
        if share <= 0 or rng.random() >= share:
            return None
        angle, distance = rng.uniform(0, 2 * np.pi), rng.uniform(*GRASP_OFFSET_RANGE)
        return cls(emulator, distance * np.array([np.cos(angle), np.sin(angle), 0.0]), carried=bool(rng.random() < 0.5))

    def describe(self) -> dict[str, Any]:
        return {"offset_m": np.round(self.offset, 4).tolist(), "carried": self.carried}

    def executed(self, action: np.ndarray, phase: str) -> np.ndarray:
        self.spent |= phase in ("reopen", "lift")
        on = phase == "approach" or (self.carried and phase in ("descend", "close"))
        goal = 1.0 if on and not self.spent else 0.0
        self.scale += float(np.clip(goal - self.scale, -_OFFSET_RAMP, _OFFSET_RAMP))
        if self.scale == 0.0:
            return action
        q = action[self.arm]
        pos, rot = self.ik.site_pose(q, self.em.data.qpos)
        moved = self.ik.solve(pos + self.scale * self.offset, rot, q, qpos=self.em.data.qpos, iterations=15).q
        out = action.copy()
        out[self.arm] = moved
        return np.clip(out, self.lower, self.upper)


DEFAULT_TAKEOVER_STEPS = (15, 45)  # the learnt policy's approach and descent (~75 steps to a lifted object)


@dataclass(frozen=True)
class Takeover:
    """Another policy drives each attempt's first steps, then the expert takes over from where it left the hand
    (`Expert(takeover=True)`); only the expert's part is recorded. With the policy a learnt controller, this
    shows it the way to the grasp from the states it drives itself into, which the expert's own demonstrations
    never reach — the data-aggregation idea of DAgger (Ross et al. 2011), labelled by the privileged expert.

    `policy` is a `sim_robot.evaluation` policy factory (seed -> Policy, picklable for spawned workers), `name`
    what the manifest records of it; the hand-over step is drawn per attempt from `steps` (inclusive).

    With `alone` the expert never takes over: the policy drives the whole attempt (until the target is up and
    settled, or `steps[1]` steps, the evaluation's rule) and the attempt is kept, all of it, when the policy
    lifted and held the target — the policy's own successes, to fine-tune it on (self-imitation: behaviour
    cloning of a policy's filtered rollouts).

    With `recover` as well, the expert takes over only when the policy's hand has closed on nothing (the way a
    learnt controller's failed grasps end): it opens the hand, goes back to its standoff and grasps again, and
    when the target is lifted and held the expert's part is kept, from the hand closed on nothing on (the
    policy's steps before it led to the miss: teaching them would teach the miss). Expert demonstrations never
    close on nothing, so they never show the way out of it. The policy's own successes are kept whole."""

    policy: Any
    name: str
    steps: tuple[int, int] = DEFAULT_TAKEOVER_STEPS
    alone: bool = False
    recover: bool = False

    def __post_init__(self) -> None:
        lo, hi = self.steps
        if not 1 <= lo <= hi:
            raise ValueError(f"takeover steps must satisfy 1 <= first <= last, got {lo}:{hi}")
        if self.recover and not self.alone:
            raise ValueError("a recovering takeover needs the policy driving whole attempts (alone=True)")

    def describe(self) -> dict[str, Any]:
        return {"policy": self.name, "steps": list(self.steps), **({"alone": True} if self.alone else {}),
                **({"recover": True} if self.recover else {})}

    def step(self, seed: int) -> int:
        return int(np.random.default_rng(derive_seed(seed, 4)).integers(self.steps[0], self.steps[1] + 1))


def record_attempt(
    attempt: Attempt,
    resolution: tuple[int, int],
    staged: str | None,
    *,
    hold_seconds: float,
    execution_noise: float = 0.0,
    table_masks: bool = False,
    lookahead: bool = True,
    grasp_offsets: float = 0.0,
    noise_phases: Sequence[str] = NOISY_PHASES,
    takeover: Takeover | None = None,
) -> dict[str, Any]:
    """Run the expert once with recording; on success write the episode to `staged`. Returns a summary.

    With `execution_noise` [rad, std] the arm executes perturbed targets during `noise_phases` while the
    recorded actions stay the expert's (`ExecutionNoise`); with `table_masks` where each camera sees the table
    top is recorded too; `lookahead=False` records the expert's first-choice grasp without trying it first;
    with `grasp_offsets` that share of the attempts executes its grasp beside the object (`GraspOffset`) and
    the expert retries once after closing on nothing; with `takeover` another policy drives the first steps and
    the episode holds the expert's part only (`Takeover`)."""
    _init_worker()
    from sim_robot.emulator import Emulator
    from sim_robot.expert import Expert
    from sim_robot.success import hold_test

    t0 = time.perf_counter()
    sizes = {"head": tuple(resolution), "wrist": tuple(resolution)}
    scene_id = str(getattr(attempt.scene, "id", attempt.index))
    split = str(getattr(attempt.scene, "split", ""))
    summary: dict[str, Any] = {"attempt": attempt.index, "scene_id": scene_id, "split": split,
                               "target": attempt.target, "seed": attempt.seed}
    with Emulator(attempt.scene, camera_sizes=sizes, seed=attempt.seed) as em:
        # Pass 1, physics only (but for what a taking-over policy renders): the expert and the paper's hold test
        # decide whether the attempt is kept. Rendering is most of an attempt's cost, so failures (often a third
        # or more) never pay for it.
        states, actions, executed = [], [], []
        start = 0  # the first step recorded: the expert's first
        alone = takeover is not None and takeover.alone
        recover = takeover is not None and takeover.recover
        expert = offset = None
        closed_on_nothing_at = None
        if takeover is not None:
            from sim_robot.evaluation import LIFT_SETTLE_STEPS, expert_grasp, lifted, observe
            from sim_robot.spec import CLOSED_ON_NOTHING

            kind = expert_grasp(em, attempt.target)  # before the policy moves anything
            start = takeover.step(attempt.seed)
            policy = takeover.policy(attempt.seed)
            policy.reset(em, attempt.target)
            started_at, up = em.sim_time, 0
            try:
                for _ in range(start):
                    states.append(em.state())
                    actions.append(np.asarray(policy.act(observe(em, policy, attempt.target, started_at)),
                                              dtype=np.float64))
                    executed.append(actions[-1])
                    em.step(actions[-1])
                    up = up + 1 if alone and lifted(em, attempt.target) else 0
                    if up >= LIFT_SETTLE_STEPS:
                        break
                    if (recover and em.finger_closure() >= CLOSED_ON_NOTHING
                            and not em.hand_touching(attempt.target)):
                        closed_on_nothing_at = len(actions)
                        break
            finally:
                policy.close()
            if alone:  # the policy's own steps are the episode
                start = 0
            if closed_on_nothing_at is not None:  # but not a miss's: they would teach the miss
                start = closed_on_nothing_at
            summary["takeover_step"] = start
            if closed_on_nothing_at is not None:
                summary["closed_on_nothing_at"] = closed_on_nothing_at
        if not alone or closed_on_nothing_at is not None:
            expert = Expert(em, attempt.target, seed=attempt.seed, lookahead=lookahead,
                            retries=1 if grasp_offsets > 0 else 0, takeover=takeover is not None)
            kind = expert.plan.kind
            if takeover is not None:
                summary["takeover_phase"] = expert.phase
            noise = ExecutionNoise(execution_noise, derive_seed(attempt.seed, 2), noise_phases)
            offset = GraspOffset.draw(em, derive_seed(attempt.seed, 3), grasp_offsets)
            while not expert.done:
                states.append(em.state())
                phase = expert.phase
                a = expert.act()
                actions.append(a)
                executed.append(noise.executed(a if offset is None else offset.executed(a, phase), phase))
                em.step(executed[-1])
        ok, reason = hold_test(em, attempt.target, actions[-1], seconds=hold_seconds)
        summary.update(success=ok, reason=reason, steps=len(actions), grasp=kind,
                       retried=bool(expert and expert.retried), **({"grasp_offset": offset.describe()} if offset else {}))
        if ok and staged is not None:
            # Pass 2: replay the same actions from the same reset with rendering. MuJoCo is deterministic,
            # so this is the kept rollout; the state check proves it.
            em.reset(attempt.seed)
            heads, wrists, masks = [], [], []
            tables: dict[str, list[np.ndarray]] = {"head": [], "wrist": []}
            for t, a in enumerate(executed):
                if not np.array_equal(em.state(), states[t]):
                    raise RuntimeError(f"scene {scene_id!r} attempt {attempt.index}: replay diverged at step {t}; "
                                       "the emulator is not deterministic, recording would not match its test")
                if t < start:
                    em.step(a)
                    continue
                # Observation first, then the action that answers it: (o_t, a_t) as the controller learns them.
                heads.append(em.render("head"))
                wrists.append(em.render("wrist"))
                masks.append(em.object_mask(attempt.target, "head"))
                for camera in tables if table_masks else ():
                    tables[camera].append(em.table_mask(camera))
                em.step(a)
            data = EpisodeData(
                head=np.stack(heads), wrist=np.stack(wrists), state=np.stack(states[start:]),
                action=np.stack(actions[start:]),
                mask=np.stack(masks), scene=attempt.scene.model_dump(mode="json"), scene_id=scene_id, split=split,
                target=attempt.target, success=True,
                extra={"attempt": attempt.index, "seed": attempt.seed, "grasp": kind,
                       # which of the expert's grasps its look-ahead took
                       **({"strategy": asdict(expert.strategy)} if expert else {}),
                       **({"retried": expert.retried} if grasp_offsets > 0 else {}),
                       **({"grasp_offset": offset.describe()} if offset else {}),
                       **{k: summary[k] for k in ("takeover_step", "takeover_phase", "closed_on_nothing_at")
                          if k in summary}},
                **({f"{c}_table": np.stack(m) for c, m in tables.items()} if table_masks else {}),
            )
            if data.camera_sizes != sizes:
                raise RuntimeError(f"scene {scene_id!r}: rendered {data.camera_sizes}, asked for {sizes} "
                                   "(does the scene override camera sizes?)")
            write_episode(staged, data)
            summary["staged"] = staged
    summary["wall_s"] = time.perf_counter() - t0
    return summary


def _record_job(job: tuple) -> dict[str, Any]:
    attempt, resolution, staged, options = job
    return record_attempt(attempt, resolution, staged, **options)


# ------------------------------------------------------------------------------------------------ collecting
def collect(
    out_dir: str | Path,
    episodes: int,
    split: str | None = None,
    seed: int = 0,
    workers: int = 1,
    resolution: tuple[int, int] = DEFAULT_RESOLUTION,
    progress: bool = True,
    *,
    scenes: Sequence[Any] | None = None,
    hold_seconds: float | None = None,
    execution_noise: float = 0.0,
    table_masks: bool = False,
    lookahead: bool = True,
    grasp_offsets: float = 0.0,
    noise_phases: Sequence[str] = NOISY_PHASES,
    takeover: Takeover | None = None,
) -> CollectReport:
    """Record until the dataset at `out_dir` holds `episodes` successful demonstrations.

    `split` names a split of `sim_robot.splits` (or pass `scenes`, a list cycled through). Rerunning with the
    same arguments resumes; a larger `episodes` extends the dataset with the same sequence. `table_masks` also
    records where each camera sees the table top (`head_table`, `wrist_table`). `lookahead=False` records the
    expert without its look-ahead (`EXPERT_NAME_NO_LOOKAHEAD`: the grasps scripted-expert-v2 planned).
    `grasp_offsets` records that share of the demonstrations with the grasp executed beside the object, carried
    into a retry or corrected on the way down (`GraspOffset`). `noise_phases` names the expert's phases in which
    the execution noise is drawn (`NOISY_PHASES` by default). With `takeover` another policy drives each
    attempt's first steps and the expert's part from there is recorded (`Takeover`).
    """
    from sim_robot.success import HOLD_SECONDS

    if episodes < 0:
        raise ValueError(f"episodes must be >= 0, got {episodes}")
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    hold = HOLD_SECONDS if hold_seconds is None else float(hold_seconds)
    resolution = (int(resolution[0]), int(resolution[1]))
    source = SceneSource(split, seed, scenes)
    if execution_noise < 0:
        raise ValueError(f"execution_noise must be >= 0 rad, got {execution_noise}")
    collection = {"expert": EXPERT_NAME if lookahead else EXPERT_NAME_NO_LOOKAHEAD, **source.describe(), "seed": seed, "hold_seconds": hold,
                  "resolution": list(resolution)}
    from sim_robot.expert import PHASES, RETRY_PHASES

    phase_names = list(dict.fromkeys(name for name, _ in PHASES + RETRY_PHASES))
    if not noise_phases or set(noise_phases) - set(phase_names):
        raise ValueError(f"noise_phases must be some of the expert's phases {', '.join(phase_names)}, "
                         f"got {list(noise_phases)}")
    if execution_noise:  # only when used, so datasets recorded before the option existed stay resumable
        collection["execution_noise"] = float(execution_noise)
        if tuple(noise_phases) != NOISY_PHASES:
            collection["noise_phases"] = list(noise_phases)
    if table_masks:
        collection["table_masks"] = True
    if not 0 <= grasp_offsets <= 1:
        raise ValueError(f"grasp_offsets is a share of the attempts, 0..1, got {grasp_offsets}")
    if grasp_offsets:
        collection["grasp_offsets"] = float(grasp_offsets)
    if takeover is not None:
        if takeover.alone and (execution_noise or grasp_offsets):
            raise ValueError("a policy driving whole attempts (takeover alone) records its own actions: execution "
                             "noise and grasp offsets apply to the expert's")
        collection["takeover"] = takeover.describe()
    t0 = time.perf_counter()
    writer = DatasetWriter(out_dir, camera_sizes={"head": resolution, "wrist": resolution}, collection=collection)
    try:
        start_eps, start_fail = len(writer.episodes), len(writer.failures)
        done = {e.extra.get("attempt") for e in writer.episodes} | {f.get("attempt") for f in writer.failures}
        next_k = len(done)
        if done != set(range(next_k)):
            raise RuntimeError(f"{out_dir}: recorded attempts are not a prefix 0..{next_k - 1}: the manifest was "
                               "edited or written by another tool")
        # A learnt policy driving alone fails as often as it fails: only a broken expert is worth stopping for.
        ratio = MAX_POLICY_FAILURE_RATIO if takeover is not None and takeover.alone else MAX_FAILURE_RATIO
        max_failures = int(ratio * episodes) + _FAILURE_MARGIN
        from tqdm import tqdm

        bar = tqdm(total=episodes, initial=min(start_eps, episodes), desc="collect", unit="demo",
                   disable=not progress, dynamic_ncols=True)

        def handle(result: dict[str, Any]) -> None:
            if result["success"]:
                writer.commit(result["staged"])
                bar.update(1)
            else:
                writer.record_failure({k: result[k] for k in ("attempt", "scene_id", "target", "seed", "reason")})
                bar.set_postfix(failed=len(writer.failures))
                if len(writer.failures) - start_fail > max_failures:
                    raise RuntimeError(f"{len(writer.failures) - start_fail} failed attempts for {episodes} "
                                       f"episodes of {source.describe()}: is the expert broken on these scenes? "
                                       f"last: {result['scene_id']}: {result['reason']}")

        def job(k: int) -> tuple:
            return (source.attempt(k), resolution, str(writer.staging_dir()),
                    {"hold_seconds": hold, "execution_noise": execution_noise, "table_masks": table_masks,
                     "lookahead": lookahead, "grasp_offsets": grasp_offsets,
                     "noise_phases": tuple(noise_phases), "takeover": takeover})

        if workers == 1:
            while len(writer.episodes) < episodes:
                handle(_record_job(job(next_k)))
                next_k += 1
        else:
            render_threads = max(1, (os.cpu_count() or 1) // workers)
            inflight: deque[int] = deque()  # attempt indices in flight, in commit order
            crashes = 0
            while len(writer.episodes) < episodes:
                with ProcessPoolExecutor(workers, mp_context=mp.get_context("spawn"), initializer=_init_worker,
                                         initargs=(render_threads,)) as pool:
                    # After a worker died, the attempts it took down are run again: each is deterministic.
                    futures = {k: pool.submit(_record_job, job(k)) for k in inflight}
                    try:
                        while len(writer.episodes) < episodes:
                            # Never more in flight than could still be needed: nothing past the target is recorded.
                            while len(inflight) < 2 * workers and len(writer.episodes) + len(inflight) < episodes:
                                futures[next_k] = pool.submit(_record_job, job(next_k))
                                inflight.append(next_k)
                                next_k += 1
                            result = futures.pop(inflight[0]).result()
                            inflight.popleft()
                            handle(result)
                    except BrokenProcessPool as exc:
                        # A worker killed by a signal (a segfault in libc once in ~600 attempts on 2026-12-18, the
                        # OOM killer) would otherwise leave its attempt unanswered and the collection hanging.
                        crashes += 1
                        if crashes > MAX_WORKER_CRASHES:
                            raise RuntimeError(f"{out_dir}: recording workers died {crashes} times (last with "
                                               f"attempts {list(inflight)} in flight); the episodes kept so far "
                                               "are listed: rerun the same command to resume") from exc
                        bar.write(f"a recording worker died ({exc}); attempts {list(inflight)} start again",
                                  file=sys.stderr)
        bar.close()
        return CollectReport(path=str(out_dir), episodes=len(writer.episodes),
                             new_episodes=len(writer.episodes) - start_eps, failures=len(writer.failures),
                             new_failures=len(writer.failures) - start_fail, wall_s=time.perf_counter() - t0,
                             disk_bytes=sum(f.stat().st_size for f in Path(out_dir).rglob("*") if f.is_file()))
    finally:
        writer.close()
