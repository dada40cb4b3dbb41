import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import zarr

from sim_robot.dataset import (
    EPISODES_DIR,
    FORMAT,
    FORMAT_VERSION,
    MANIFEST,
    STAGING_DIR,
    Dataset,
    DatasetError,
    DatasetWriter,
    EpisodeData,
    write_episode,
)
from sim_robot.spec import ROBOT

SIZES = {"head": (32, 24), "wrist": (16, 12)}


def _episode(steps: int, seed: int, target: str = "cup") -> EpisodeData:
    rng = np.random.default_rng(seed)
    return EpisodeData(
        head=rng.integers(0, 256, (steps, 24, 32, 3), dtype=np.uint8),
        wrist=rng.integers(0, 256, (steps, 12, 16, 3), dtype=np.uint8),
        state=rng.normal(size=(steps, 13)), action=rng.normal(size=(steps, 13)),
        mask=rng.random((steps, 24, 32)) > 0.7,
        scene={"id": f"scene-{seed}", "objects": [{"name": target}]}, scene_id=f"scene-{seed}", split="train",
        target=target, extra={"attempt": seed},
    )


@pytest.fixture
def written(tmp_path):
    eps = [_episode(5, 0), _episode(3, 1, "can"), _episode(4, 2)]
    with DatasetWriter(tmp_path / "ds", camera_sizes=SIZES, collection={"split": "train"}) as w:
        for e in eps:
            w.append(e)
        w.record_failure({"attempt": 3, "reason": "dropped"})
    return tmp_path / "ds", eps


def test_round_trip(written):
    path, eps = written
    ds = Dataset(path)
    assert len(ds) == 3 and ds.total_steps == 12
    for i, src in enumerate(eps):
        got = ds.episode(i).load()
        for name in ("head", "wrist", "mask"):
            assert np.array_equal(got[name], getattr(src, name)), name
        assert got["state"].dtype == np.float32 and got["mask"].dtype == bool
        np.testing.assert_array_equal(got["state"], src.state.astype(np.float32))
        np.testing.assert_array_equal(got["action"], src.action.astype(np.float32))
        assert ds.episode(i).scene == src.scene
    assert ds.episodes[1].target == "can" and ds.episodes[1].extra == {"attempt": 1}
    assert ds.camera_sizes == SIZES


def test_manifest(written):
    path, _ = written
    m = json.loads((path / MANIFEST).read_text())
    assert m["format"] == FORMAT and m["format_version"] == FORMAT_VERSION
    assert m["robot"]["joint_names"] == list(ROBOT.joint_names) and m["robot"]["control_hz"] == ROBOT.control_hz
    assert m["camera_sizes"] == {"head": [32, 24], "wrist": [16, 12]}
    assert [e["key"] for e in m["episodes"]] == ["episode_000000", "episode_000001", "episode_000002"]
    assert [(e["scene_id"], e["steps"], e["success"]) for e in m["episodes"]] == [
        ("scene-0", 5, True), ("scene-1", 3, True), ("scene-2", 4, True)]
    assert m["failures"] == [{"attempt": 3, "reason": "dropped"}]
    assert set(m["arrays"]) == {"head", "wrist", "state", "action", "mask"}


def test_step_index_helpers(written):
    path, eps = written
    ds = Dataset(path)
    steps = ds.steps()
    assert steps.shape == (12, 2)
    assert steps[:6].tolist() == [[0, 0], [0, 1], [0, 2], [0, 3], [0, 4], [1, 0]]
    for g, (e, t) in enumerate(steps.tolist()):
        assert ds.locate(g) == (e, t) and ds.global_index(e, t) == g
    s = ds.step(2, 3)
    assert np.array_equal(s["head"], eps[2].head[3]) and s["state"].shape == (13,)
    with pytest.raises(IndexError):
        ds.locate(12)
    with pytest.raises(IndexError):
        ds.step(1, 3)


def test_opening_is_lazy(written):
    path, eps = written
    moved = path.parent / "moved_away"
    (path / EPISODES_DIR).rename(moved)
    ds = Dataset(path)  # metadata only: works without any episode data on disk
    assert len(ds) == 3 and [e.steps for e in ds.episodes] == [5, 3, 4]
    ep = ds.episode(0)
    with pytest.raises(DatasetError, match="missing"):
        ep.head
    moved.rename(path / EPISODES_DIR)
    head = Dataset(path).episode(0).head
    assert isinstance(head, zarr.Array) and head.chunks == (1, 24, 32, 3)  # one frame per chunk
    assert np.array_equal(head[2], eps[0].head[2])


def test_interrupted_writes_are_ignored_and_cleaned(written):
    path, _ = written
    # A crash mid-episode leaves a staged directory; a crash between rename and manifest update leaves an
    # unlisted episode directory. Neither is part of the dataset, and the next writer removes both.
    staged = path / STAGING_DIR / "deadbeef"
    write_episode(staged, _episode(2, 9))
    write_episode(path / EPISODES_DIR / "episode_000003", _episode(2, 10))
    assert len(Dataset(path)) == 3
    with DatasetWriter(path, camera_sizes=SIZES, collection={"split": "train"}) as w:
        assert not staged.exists() and not (path / EPISODES_DIR / "episode_000003").exists()
        info = w.append(_episode(6, 11))
    assert info.key == "episode_000003" and info.index == 3
    ds = Dataset(path)
    assert len(ds) == 4 and ds.episode(3).scene["id"] == "scene-11" and ds.episodes[3].steps == 6
    assert not (path / STAGING_DIR).exists()


def test_reopen_with_other_recipe_is_refused(written):
    path, _ = written
    with pytest.raises(DatasetError, match="collected with"):
        DatasetWriter(path, camera_sizes=SIZES, collection={"split": "unseen-objects"})
    with pytest.raises(DatasetError, match="recorded at"):
        DatasetWriter(path, camera_sizes={"head": (64, 48), "wrist": (16, 12)}, collection={"split": "train"})


def test_one_writer_at_a_time(tmp_path):
    with DatasetWriter(tmp_path, camera_sizes=SIZES):
        with pytest.raises(DatasetError, match="another process"):
            DatasetWriter(tmp_path, camera_sizes=SIZES)


def test_bad_episode_shapes():
    e = _episode(3, 0)
    with pytest.raises(ValueError, match="mask must match"):
        EpisodeData(head=e.head, wrist=e.wrist, state=e.state, action=e.action, mask=e.mask[:, :5],
                    scene={}, scene_id="x", split="train", target="cup")
    with pytest.raises(ValueError, match="state must have shape"):
        EpisodeData(head=e.head, wrist=e.wrist, state=e.state[:, :7], action=e.action, mask=e.mask,
                    scene={}, scene_id="x", split="train", target="cup")


def test_not_a_dataset(tmp_path):
    with pytest.raises(DatasetError, match="not a dexgrasp dataset"):
        Dataset(tmp_path)


def test_dataset_module_does_not_import_mujoco():
    code = ("import sys, sim_robot.dataset; bad = [m for m in sys.modules if m.split('.')[0] == 'mujoco' "
            "or m in ('sim_robot.emulator', 'sim_robot.world', 'sim_robot.expert')]; print(bad); "
            "sys.exit(1 if bad else 0)")
    root = Path(__file__).resolve().parents[2]
    proc = subprocess.run([sys.executable, "-c", code], cwd=root, capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": str(root)})
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_refused_writer_releases_the_dataset(written):
    path, _ = written
    with pytest.raises(DatasetError):
        DatasetWriter(path, camera_sizes=SIZES, collection={"split": "other"})
    with DatasetWriter(path, camera_sizes=SIZES, collection={"split": "train"}) as w:
        assert len(w.episodes) == 3


def test_a_union_reads_several_datasets_as_one_in_order(written, tmp_path):
    from sim_robot.dataset import DatasetUnion

    path, eps = written
    with DatasetWriter(tmp_path / "more", camera_sizes=SIZES, collection={"split": "train", "takeover": 1}) as w:
        w.append(_episode(6, 9, "ball"))
    union = DatasetUnion([path, tmp_path / "more"])
    assert len(union) == 4 and [e.target for e in union.episodes] == ["cup", "can", "cup", "ball"]
    assert union.total_steps == 5 + 3 + 4 + 6 and union.locate(12) == (3, 0)
    assert np.array_equal(union.episode(3).head[:], _episode(6, 9, "ball").head)
    assert np.array_equal(union.step(1, 2)["action"], eps[1].action[2])
    assert [c["takeover"] if "takeover" in c else None for c in union.collection["union"]] == [None, 1]
    assert len(DatasetUnion([path, tmp_path / "more"], limit=2)) == 2
    with DatasetWriter(tmp_path / "other", camera_sizes={"head": (32, 24), "wrist": (32, 24)}, collection={}) as w:
        w.append(EpisodeData(**{**_episode(2, 3).__dict__, "wrist": np.zeros((2, 24, 32, 3), np.uint8)}))
    with pytest.raises(DatasetError, match="camera_sizes"):
        DatasetUnion([path, tmp_path / "other"])
