import json

import numpy as np
import pytest

from sim_robot import recorder
from sim_robot.dataset import MANIFEST, Dataset, DatasetError
from sim_robot.recorder import collect, parse_resolution
from sim_test_scenes import BOX, CAN, alone

RES = (64, 48)
HOLD = 1.0  # [s] the paper's 20 s is exercised by the benchmark; the bookkeeping is the same

SCENES = [alone(BOX), alone(CAN)]  # the expert grasps these reliably: the tests do not depend on its failure rate


def _collect(path, n, **kw):
    kw.setdefault("scenes", SCENES)
    return collect(path, n, seed=7, resolution=RES, progress=False, hold_seconds=HOLD, **kw)


@pytest.fixture(scope="module")
def two(tmp_path_factory):
    path = tmp_path_factory.mktemp("rec") / "ds"
    return path, _collect(path, 2)


def test_records_two_episodes(two):
    path, report = two
    assert report.episodes == report.new_episodes == 2 and report.disk_bytes > 0
    ds = Dataset(path)
    assert len(ds) == 2 and ds.camera_sizes == {"head": RES, "wrist": RES}
    assert [e.target for e in ds.episodes] == ["box", "can"]
    assert ds.collection["seed"] == 7 and ds.collection["resolution"] == list(RES)
    for i in range(2):
        ep, info = ds.episode(i), ds.episodes[i]
        assert 60 <= info.steps <= 100  # about 75 control steps, like the paper's demonstrations
        assert ep.head.shape == (info.steps, 48, 64, 3) and ep.wrist.shape == (info.steps, 48, 64, 3)
        assert ep.mask.shape == (info.steps, 48, 64) and ep.state.shape == ep.action.shape == (info.steps, 13)
        assert ep.mask[0].any(), "the target is visible in the first head image"
        assert ep.scene["id"] == SCENES[i].id
        state, action = np.asarray(ep.state), np.asarray(ep.action)
        # s_{t+1} follows a_t: the arm tracks its targets closely at 20 Hz.
        assert np.abs(state[1:, :7] - action[:-1, :7]).max() < 0.1
    assert json.loads((path / MANIFEST).read_text())["failures"] == []


def test_resume_continues_with_the_same_episodes(tmp_path, two):
    _collect(tmp_path / "a", 1)
    again = _collect(tmp_path / "a", 1)  # nothing left to do
    assert again.new_episodes == 0
    _collect(tmp_path / "a", 2)
    a, b = Dataset(tmp_path / "a"), Dataset(two[0])
    assert [e.to_json() for e in a.episodes] == [e.to_json() for e in b.episodes]
    for i in range(2):
        assert np.array_equal(a.episode(i).action[:], b.episode(i).action[:])
        assert np.array_equal(a.episode(i).head[:], b.episode(i).head[:])


def test_failures_are_counted_not_kept(tmp_path, monkeypatch):
    real = recorder.record_attempt

    def flaky(attempt, resolution, staged, **kw):
        if attempt.index == 0:
            return {"attempt": 0, "scene_id": "x", "split": "", "target": attempt.target, "seed": attempt.seed,
                    "success": False, "reason": "dropped (simulated)"}
        return real(attempt, resolution, staged, **kw)

    monkeypatch.setattr(recorder, "record_attempt", flaky)
    report = _collect(tmp_path / "ds", 1)
    assert (report.episodes, report.failures) == (1, 1)
    ds = Dataset(tmp_path / "ds")
    assert ds.failures[0]["reason"] == "dropped (simulated)" and ds.episodes[0].extra["attempt"] == 1
    assert set(ds.episodes[0].extra["strategy"]) == {"kind", "rank", "yaw"}, "the look-ahead's choice is recorded"
    # Scene list cycles: attempt 1 is the second scene.
    assert ds.episodes[0].target == "can"


def test_resume_with_other_arguments_is_refused(two):
    with pytest.raises(DatasetError, match="collected with"):
        collect(two[0], 3, scenes=SCENES, seed=8, resolution=RES, progress=False, hold_seconds=HOLD)


def test_parse_resolution():
    assert parse_resolution("320x240") == (320, 240)
    with pytest.raises(ValueError, match="640x480"):
        parse_resolution("320*240")


@pytest.mark.slow
def test_parallel_workers_match_serial(tmp_path, two):
    _collect(tmp_path / "parallel", 2, workers=2)
    a, b = Dataset(two[0]), Dataset(tmp_path / "parallel")
    assert [e.to_json() for e in a.episodes] == [e.to_json() for e in b.episodes]
    assert np.array_equal(a.episode(1).mask[:], b.episode(1).mask[:])


@pytest.mark.slow
def test_a_worker_that_dies_costs_its_attempts_not_the_collection(tmp_path, two, capsys):
    import multiprocessing
    import os
    import signal
    import threading
    import time

    done: dict = {}
    thread = threading.Thread(target=lambda: done.update(report=_collect(tmp_path / "crash", 2, workers=2)))
    thread.start()
    deadline = time.monotonic() + 60
    while not multiprocessing.active_children() and time.monotonic() < deadline:
        time.sleep(0.05)
    os.kill(multiprocessing.active_children()[0].pid, signal.SIGKILL)  # as a segfault or the OOM killer would
    thread.join(timeout=300)
    assert not thread.is_alive(), "the collection hung on the dead worker's attempt"
    assert "start again" in capsys.readouterr().err
    a, b = Dataset(two[0]), Dataset(tmp_path / "crash")
    assert done["report"].episodes == 2 and [e.to_json() for e in a.episodes] == [e.to_json() for e in b.episodes]


@pytest.mark.slow
def test_split_scenes(tmp_path):
    report = collect(tmp_path / "ds", 1, split="single-seen", seed=0, resolution=RES, progress=False,
                     hold_seconds=HOLD)
    ds = Dataset(tmp_path / "ds")
    assert report.episodes == 1 and ds.episodes[0].split == "single-seen"
    from sim_robot.scene import parse_scenes

    assert parse_scenes(ds.episode(0).scene)[0].id == ds.episodes[0].scene_id


def test_execution_noise_perturbs_the_arm_not_the_record(tmp_path, two):
    report = _collect(tmp_path / "noisy", 1, execution_noise=0.03)
    assert report.episodes == 1
    noisy, clean = Dataset(tmp_path / "noisy"), Dataset(two[0])
    assert noisy.collection["execution_noise"] == 0.03 and "execution_noise" not in clean.collection
    n_state, c_state = np.asarray(noisy.episode(0).state), np.asarray(clean.episode(0).state)
    n_action, c_action = np.asarray(noisy.episode(0).action), np.asarray(clean.episode(0).action)
    steps = min(len(n_action), len(c_action), 25)  # transfer and approach: before any contact
    # The arm went elsewhere, yet the recorded targets are the expert's nominal ones: recoveries, not noise.
    assert np.abs(n_state[1:steps, :7] - c_state[1:steps, :7]).max() > 0.01
    assert np.allclose(n_action[:steps], c_action[:steps], atol=1e-6)


def test_table_masks_are_recorded_on_request(tmp_path, two):
    _collect(tmp_path / "tables", 1, table_masks=True)
    tables, plain = Dataset(tmp_path / "tables"), Dataset(two[0])
    assert tables.collection["table_masks"] is True and "table_masks" not in plain.collection
    ep = tables.episode(0)
    assert ep.has_table_masks and not plain.episode(0).has_table_masks
    head_table, wrist_table, target = np.asarray(ep.head_table), np.asarray(ep.wrist_table), np.asarray(ep.mask)
    assert head_table.shape == target.shape and wrist_table.shape == np.asarray(ep.wrist).shape[:3]
    # The head camera looks down on the table, which fills much of its view around the object, never under it.
    assert 0.2 < head_table[0].mean() < 0.95 and not (head_table & target).any()
    # The white table top is bright in the image where its mask is set.
    assert np.asarray(ep.head[0])[head_table[0]].mean() > 150
    assert set(ep.step(3)) >= {"head_table", "wrist_table"} and "head_table" not in plain.episode(0).step(3)
    with pytest.raises(DatasetError, match="no head_table"):
        plain.episode(0).head_table


def test_execution_noise_is_correlated_bounded_and_arm_only():
    noise = recorder.ExecutionNoise(0.02, seed=3)
    a = np.zeros(13)
    offsets = np.array([noise.executed(a, "transfer") for _ in range(4000)])
    assert np.all(offsets[:, 7:] == 0), "the hand executes the expert's targets"
    assert 0.015 < offsets[200:, :7].std() < 0.025
    lag1 = np.corrcoef(offsets[200:-1, 0], offsets[201:, 0])[0, 1]
    assert lag1 > 0.6, "a drifting tracking error, not white jitter"
    after = np.array([noise.executed(a, "close") for _ in range(40)])
    assert np.abs(after[-1]).max() < 1e-3 < np.abs(after[0]).max(), "decays to nothing near the object"
    assert recorder.ExecutionNoise(0.0, seed=3).executed(a, "transfer") is a


def test_execution_noise_can_be_carried_into_the_descent(tmp_path):
    a = np.zeros(13)
    default, descent = (recorder.ExecutionNoise(0.02, seed=3, phases=p)
                        for p in (recorder.NOISY_PHASES, ("transfer", "approach", "descend")))
    quiet = np.array([default.executed(a, "descend") for _ in range(40)])
    noisy = np.array([descent.executed(a, "descend") for _ in range(40)])
    assert np.abs(quiet).max() == 0 and np.abs(noisy[10:, :7]).std() > 0.01
    with pytest.raises(ValueError, match="expert's phases.*'hover'"):
        recorder.collect(tmp_path / "x", 1, split="single-seen", execution_noise=0.02, noise_phases=("hover",))


def test_without_lookahead_the_expert_is_named_apart_and_takes_its_first_choice(tmp_path, two):
    _collect(tmp_path / "first", 1, lookahead=False)
    first = Dataset(tmp_path / "first")
    assert first.collection["expert"] == recorder.EXPERT_NAME_NO_LOOKAHEAD != Dataset(two[0]).collection["expert"]
    assert first.episodes[0].extra["strategy"] == {"kind": None, "rank": 0, "yaw": 0.0}
    # A recording of one expert is never extended by the other.
    with pytest.raises(DatasetError, match="expert"):
        _collect(tmp_path / "first", 2)


def test_grasp_offsets_are_executed_not_recorded_and_noted_per_episode(tmp_path, two):
    _collect(tmp_path / "offsets", 2, grasp_offsets=1.0)
    ds, clean = Dataset(tmp_path / "offsets"), Dataset(two[0])
    assert ds.collection["grasp_offsets"] == 1.0 and "grasp_offsets" not in clean.collection
    for info in ds.episodes:
        offset = info.extra["grasp_offset"]
        assert recorder.GRASP_OFFSET_RANGE[0] <= np.hypot(*offset["offset_m"][:2]) <= recorder.GRASP_OFFSET_RANGE[1]
        # Only a carried offset can make the hand close beside the object (and then the expert retries); one
        # along the squeeze direction may still grasp it.
        assert info.extra["retried"] <= int(offset["carried"])
    with pytest.raises(ValueError, match="share"):
        _collect(tmp_path / "bad", 1, grasp_offsets=1.5)


def test_grasp_offset_draw_is_seeded_and_shared():
    from sim_robot.emulator import Emulator

    with Emulator(SCENES[0]) as em:
        draws = [recorder.GraspOffset.draw(em, seed, 0.5) for seed in range(200)]
        assert recorder.GraspOffset.draw(em, 3, 0.0) is None
        again = recorder.GraspOffset.draw(em, 7, 0.5)
    kept = [d for d in draws if d is not None]
    assert 0.4 < len(kept) / len(draws) < 0.6 and 0.35 < np.mean([d.carried for d in kept]) < 0.65
    assert (again is None) == (draws[7] is None) and (again is None or again.describe() == draws[7].describe())


def test_a_takeover_records_only_the_experts_part_from_where_the_policy_left_the_hand(tmp_path, two):
    from sim_robot.evaluation import ExpertPolicy, HoldStillPolicy

    # The policy: the expert itself for 20 steps (it moves the hand off home), then the expert takes over.
    takeover = recorder.Takeover(policy=ExpertPolicy, name="expert", steps=(20, 20))
    report = _collect(tmp_path / "tk", 2, takeover=takeover)
    ds, full = Dataset(tmp_path / "tk"), Dataset(two[0])
    assert report.episodes == 2 and ds.collection["takeover"] == {"policy": "expert", "steps": [20, 20]}
    for i in range(2):
        ep, info = ds.episode(i), ds.episodes[i]
        assert info.extra["takeover_step"] == 20 and info.extra["takeover_phase"] in ("transfer", "approach")
        assert ep.head.shape[0] == ep.state.shape[0] == info.steps and ep.mask[0].any()
        # It starts where the hand was after the policy's 20 steps, not at home like a full demonstration.
        # (The policy's noise draws differ from the full demonstration's, so its step 20 is near, not equal.)
        home, at_20 = (np.abs(ep.state[0] - full.episode(i).state[t]).max() for t in (0, 20))
        assert at_20 < 0.1 < home
    with pytest.raises(ValueError, match="takeover steps"):
        recorder.Takeover(policy=HoldStillPolicy, name="still", steps=(30, 20))


def test_a_policy_driving_alone_is_recorded_whole_when_it_holds_the_target(tmp_path, two):
    from sim_robot.evaluation import LIFT_SETTLE_STEPS, ExpertPolicy

    own = recorder.Takeover(policy=ExpertPolicy, name="expert", steps=(200, 200), alone=True)
    report = _collect(tmp_path / "own", 1, takeover=own)
    ds, full = Dataset(tmp_path / "own"), Dataset(two[0])
    assert report.episodes == 1 and ds.collection["takeover"]["alone"] is True
    ep, info = ds.episode(0), ds.episodes[0]
    assert info.extra["takeover_step"] == 0 and "takeover_phase" not in info.extra
    assert info.extra["grasp"] == full.episodes[0].extra["grasp"]
    # From home, the policy's own actions, ended once the target was up and settled — not after 200 steps.
    assert np.abs(ep.state[0] - full.episode(0).state[0]).max() < 1e-9
    assert ep.action.shape[0] == ep.head.shape[0] == info.steps < 200 and info.steps > LIFT_SETTLE_STEPS
    with pytest.raises(ValueError, match="execution noise"):
        _collect(tmp_path / "noisy", 1, takeover=own, execution_noise=0.02)


def _closes_at_home(seed):
    from sim_robot.evaluation import Policy
    from sim_robot.spec import ROBOT

    class ClosesAtHome(Policy):
        """Closes the hand where it is: the way a learnt controller's missed grasps end, on nothing."""

        def reset(self, emulator, target):
            self._q = emulator.state()
            self._q[ROBOT.hand_slice] = ROBOT.upper[ROBOT.hand_slice]

        def act(self, observation):
            return self._q

    return ClosesAtHome()


def test_a_recovering_takeover_records_the_experts_way_out_of_a_hand_closed_on_nothing(tmp_path):
    from sim_robot.spec import ROBOT

    own = recorder.Takeover(policy=_closes_at_home, name="closer", steps=(200, 200), alone=True, recover=True)
    report = _collect(tmp_path / "rec", 1, takeover=own)
    ds = Dataset(tmp_path / "rec")
    assert report.episodes == 1 and ds.collection["takeover"]["recover"] is True
    ep, info = ds.episode(0), ds.episodes[0]
    at = info.extra["closed_on_nothing_at"]
    assert info.extra["takeover_phase"] == "reopen" and info.extra["takeover_step"] == at > 0
    hand = ROBOT.hand_slice
    closed = ROBOT.upper[hand]
    # Only the expert's part: it starts with the hand the policy shut on nothing, and opens it again.
    state, action = np.asarray(ep.state), np.asarray(ep.action)
    assert state[0, hand].mean() > 0.8 * closed.mean() and ep.head.shape[0] == info.steps == len(action)
    assert action[:8, hand].mean() < closed.mean() and action[-1, hand].mean() > action[7, hand].mean()
    with pytest.raises(ValueError, match="whole attempts"):
        recorder.Takeover(policy=_closes_at_home, name="closer", steps=(20, 20), recover=True)
