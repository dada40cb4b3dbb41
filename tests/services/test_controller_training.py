"""Training the controller: loss goes down, resume continues exactly, features are cached, data imports."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
import zarr
from safetensors.torch import load_file

from dexgrasp_client.errors import InvalidArgument
from services.controller.augment import LightJitter, MaskPerturbation
from services.controller.data import LowDim, action_windows, grasp_balance, split_episodes
from services.controller.feature_cache import FeatureCache
from services.controller.importers import import_paper_zarr
from services.controller.policy import DiffusionPolicy, PolicyBatch
from services.controller.table_covers import TableCovers, random_cover
from services.controller.training import FINAL, LAST, LOG_FILE, BatchSource, TrainOptions, export, train
from services.features.encoders import CONV_SMALL, PATCH_DESCRIPTORS, build_encoder, to_pixels
from sim_robot.dataset import Dataset

REPO = Path(__file__).resolve().parents[2]
TINY = json.dumps({"hidden": 32, "layers": 1, "heads": 2, "horizon": 8, "execute_steps": 4, "mask_vit_layers": 1,
                   "mask_vit_heads": 4, "inference_steps": 4})


def options(data, out, **changes) -> TrainOptions:
    base = dict(preset="cpu", data=data if isinstance(data, tuple) else str(data), out=str(out), steps=20, batch_size=8, warmup_steps=2, lr=1e-3,
                val_every=10, val_samples=16, checkpoint_every=10, val_fraction=0.25, aug_variants=2, threads=1,
                progress=False, overrides=TINY)
    return TrainOptions(**{**base, **changes})


def log_records(out) -> list[dict]:
    return [json.loads(line) for line in (Path(out) / LOG_FILE).read_text().splitlines()]


def test_action_windows_pad_with_the_last_action():
    actions = np.arange(5, dtype=np.float32)[:, None].repeat(13, 1)
    w = action_windows(actions, 3)
    assert w.shape == (5, 3, 13)
    assert w[3, :, 0].tolist() == [3, 4, 4] and w[4, :, 0].tolist() == [4, 4, 4]


def test_episodes_split_into_disjoint_train_and_validation_sets():
    train_eps, val_eps = split_episodes(20, 0.1, seed=1)
    assert len(val_eps) == 2 and not set(train_eps) & set(val_eps) and len(train_eps) + len(val_eps) == 20
    assert split_episodes(1, 0.5, 0) == ([0], [])


def test_a_short_training_run_reduces_the_validation_loss_and_ships_a_loadable_policy(tiny_dataset, tmp_path):
    summary = train(options(tiny_dataset, tmp_path / "run", steps=80, val_every=20, checkpoint_every=40))
    assert summary["steps"] == 80
    val = [r["val_loss"] for r in log_records(tmp_path / "run") if "val_loss" in r]
    assert len(val) == 4 and val[-1] < 0.95 * val[0], val
    assert all(r["samples_per_s"] > 0 for r in log_records(tmp_path / "run") if "samples_per_s" in r)
    policy = DiffusionPolicy.from_checkpoint(tmp_path / "run" / FINAL)
    info = policy.info()
    assert info.image_sizes == {"head": (32, 24), "wrist": (32, 24)} and info.horizon == 8
    meta = json.loads((tmp_path / "run" / FINAL / "config.json").read_text())
    assert meta["dataset"]["fingerprint"] and meta["training"]["step"] == 80
    # The normaliser was fitted on the data: state ranges are the data's, not the identity.
    states = np.concatenate([np.asarray(ep.state[...]) for ep in Dataset(tiny_dataset)])
    assert np.all(policy.normalizer.state.low >= states.min(0) - 1e-6)
    assert not np.allclose(policy.normalizer.state.low, -1)


def test_v_prediction_in_the_state_relative_frame_trains_and_predicts(tiny_dataset, tmp_path):
    tiny = {**json.loads(TINY), "action_frame": "state-relative", "prediction_type": "v_prediction"}
    train(options(tiny_dataset, tmp_path / "run", steps=80, val_every=20, overrides=json.dumps(tiny)))
    val = [r["val_loss"] for r in log_records(tmp_path / "run") if "val_loss" in r]
    assert val[-1] < 0.95 * val[0], val
    policy = DiffusionPolicy.from_checkpoint(tmp_path / "run" / FINAL)
    assert policy.normalizer.action_frame == "state-relative"
    assert policy.scheduler.config.prediction_type == "v_prediction"
    ep = Dataset(tiny_dataset).episode(0)
    batch = PolicyBatch(head=np.asarray(ep.head[:2]), wrist=np.asarray(ep.wrist[:2]), state=np.asarray(ep.state[:2]),
                        mask=np.asarray(ep.mask[:2]), seeds=[1, 2])
    actions, _ = policy.predict(batch)
    # Decoded in robot units around each sample's own state, inside the fitted range of motions.
    motion = actions - np.asarray(ep.state[:2])[:, None]
    assert np.isfinite(actions).all() and actions.shape == (2, 8, 13)
    assert np.all(motion >= policy.normalizer.action.low - 1e-4) and np.all(motion <= policy.normalizer.action.high + 1e-4)


def test_truncated_snr_weights_lean_on_high_noise_with_a_cap():
    from services.controller.diffusion import make_scheduler
    from services.controller.presets import preset
    from services.controller.training import timestep_weights

    scheduler = make_scheduler(preset("cpu"))
    w = timestep_weights(scheduler, "truncated-snr", cap=20.0)
    assert w.shape == (50,) and torch.isclose(w.mean(), torch.tensor(1.0))
    assert torch.all(w[1:] >= w[:-1] - 1e-6), "noisier steps never weigh less"
    assert w.max() / w.min() == pytest.approx(20.0, rel=1e-4)
    assert torch.equal(timestep_weights(scheduler, "uniform", 20.0), torch.ones(50))
    with pytest.raises(Exception, match="loss weighting"):
        timestep_weights(scheduler, "min-snr", 5.0)


def test_resume_continues_from_the_saved_step_exactly(tiny_dataset, tmp_path):
    straight = train(options(tiny_dataset, tmp_path / "a", ema_decay=0.9))
    first = train(options(tiny_dataset, tmp_path / "b", ema_decay=0.9, stop_after=10))
    assert first["steps"] == 10 and (tmp_path / "b" / LAST).is_dir() and not (tmp_path / "b" / FINAL).exists()
    shipped = export(tmp_path / "b" / LAST, tmp_path / "shipped")
    assert json.loads((shipped / "config.json").read_text())["training"]["weights"] == "ema"
    assert DiffusionPolicy.from_checkpoint(shipped).info().horizon == 8
    resumed = train(options(tiny_dataset, tmp_path / "b", ema_decay=0.9))
    assert resumed["start"] == 10 and resumed["steps"] == 20 and straight["start"] == 0
    a = load_file(str(tmp_path / "a" / FINAL / "model.safetensors"))
    b = load_file(str(tmp_path / "b" / FINAL / "model.safetensors"))
    assert a.keys() == b.keys()
    assert all(torch.allclose(a[k], b[k], atol=1e-6) for k in a)


def test_resume_refuses_another_config(tiny_dataset, tmp_path):
    train(options(tiny_dataset, tmp_path / "run", stop_after=10))
    with pytest.raises(Exception, match="config differs: hidden: 32 vs 64"):
        train(options(tiny_dataset, tmp_path / "run", overrides=TINY.replace('"hidden": 32', '"hidden": 64')))


def test_fine_tuning_starts_from_the_checkpoints_weights_and_normaliser(tiny_dataset, tmp_path):
    train(options(tiny_dataset, tmp_path / "base", steps=40))
    base = DiffusionPolicy.from_checkpoint(tmp_path / "base" / FINAL)
    tuned = train(options(tiny_dataset, tmp_path / "tuned", steps=10, init_from=str(tmp_path / "base" / FINAL),
                          lr=1e-9, seed=7))
    assert tuned["start"] == 0
    # With a vanishing learning rate the weights stay the loaded ones; a fresh start (other seed) differs.
    a = load_file(str(tmp_path / "base" / FINAL / "model.safetensors"))
    b = load_file(str(tmp_path / "tuned" / FINAL / "model.safetensors"))
    assert all(torch.allclose(a[k], b[k], atol=1e-5) for k in a)
    fresh = train(options(tiny_dataset, tmp_path / "fresh", steps=10, lr=1e-9, seed=7))
    c = load_file(str(tmp_path / "fresh" / FINAL / "model.safetensors"))
    assert not all(torch.allclose(a[k], c[k], atol=1e-5) for k in a) and fresh["start"] == 0
    # Another seed holds out other episodes, so a refitted normaliser would differ; the loaded one is kept.
    refitted = DiffusionPolicy.from_checkpoint(tmp_path / "fresh" / FINAL).normalizer.to_json()
    kept = DiffusionPolicy.from_checkpoint(tmp_path / "tuned" / FINAL).normalizer.to_json()
    assert refitted != base.normalizer.to_json() and kept == base.normalizer.to_json()
    with pytest.raises(Exception, match="cannot start from it, the config differs: hidden: 32 vs 64"):
        train(options(tiny_dataset, tmp_path / "other", init_from=str(tmp_path / "base" / FINAL),
                      overrides=TINY.replace('"hidden": 32', '"hidden": 64')))
    # How the model is sampled is not part of its weights: a fine-tune may set it anew, and the result carries it.
    sampled = json.dumps({**json.loads(TINY), "noise_scale": 0.3, "inference_steps": 8, "execute_steps": 2})
    train(options(tiny_dataset, tmp_path / "resampled", steps=2, init_from=str(tmp_path / "base" / FINAL),
                  overrides=sampled))
    config = DiffusionPolicy.from_checkpoint(tmp_path / "resampled" / FINAL).config
    assert (config.noise_scale, config.inference_steps, config.execute_steps) == (0.3, 8, 2)
    # An added input starts from zero: the fine-tune's weights are the base's plus the new layers.
    placed = json.dumps({**json.loads(TINY), "mask_geometry": True})
    train(options(tiny_dataset, tmp_path / "placed", steps=2, lr=1e-9, init_from=str(tmp_path / "base" / FINAL),
                  overrides=placed))
    c = load_file(str(tmp_path / "placed" / FINAL / "model.safetensors"))
    assert all(torch.allclose(a[k], c[k], atol=1e-5) for k in a)
    assert sorted(set(c) - set(a)) == [k for k in sorted(c) if k.startswith("observation.geometry_mlp.")] != []
    assert DiffusionPolicy.from_checkpoint(tmp_path / "placed" / FINAL).config.mask_geometry


def test_frozen_features_are_computed_once_and_match_the_encoder(tiny_dataset, tmp_path):
    dataset = Dataset(tiny_dataset)
    encoder = build_encoder(PATCH_DESCRIPTORS)
    cache = FeatureCache(tmp_path, dataset, {"head": encoder, "wrist": encoder}, variants=2)
    cache.build([0, 1], progress=False)
    path = cache.token_path(1, "head", 0)
    stamp = path.stat().st_mtime_ns
    cache.build([0, 1, 2], progress=False)  # only episode 2 is new
    assert path.stat().st_mtime_ns == stamp and cache.token_path(2, "wrist", 1).is_file()
    cached = cache.open([1]).gather("head", np.array([0]), np.array([5]), np.array([0]))
    frame = np.asarray(dataset.episode(1).head[5])[None]
    with torch.inference_mode():
        want = encoder(to_pixels(frame, encoder.spec.input_size))
    assert torch.allclose(cached.float(), want, atol=1e-2)
    jittered = cache.open([1]).gather("head", np.array([0]), np.array([5]), np.array([1]))
    assert not torch.allclose(jittered.float(), cached.float(), atol=1e-2)


def test_a_trainable_encoder_trains_from_cached_pixels(tiny_dataset, tmp_path):
    summary = train(options(tiny_dataset, tmp_path / "run", preset="cpu-trainable", steps=6, val_every=6,
                            checkpoint_every=6))
    assert summary["steps"] == 6
    dataset = Dataset(tiny_dataset)
    encoder = build_encoder(CONV_SMALL)
    cache = FeatureCache(tmp_path / "run" / "feature_cache", dataset, {"head": encoder, "wrist": encoder})
    cached = np.load(cache.pixel_path(1, "wrist"))
    assert cached.dtype == np.uint8 and cached.shape == (dataset.episodes[1].steps, 3, 112, 112)
    want = to_pixels(np.asarray(dataset.episode(1).wrist[...]), 112)
    assert (torch.from_numpy(cached).float() / 255 - want).abs().max() <= 0.5 / 255 + 1e-6
    drawn = cache.open([1]).gather("wrist", np.array([0]), np.array([3]), np.array([0]))
    assert torch.allclose(drawn, want[3:4], atol=1 / 255)
    # The encoder learnt: its weights left their random initialisation.
    from services.controller.policy import build_model
    from services.controller.presets import preset

    torch.manual_seed(42)
    init = build_model(preset("cpu-trainable", **json.loads(TINY))).state_dict()
    trained = load_file(str(tmp_path / "run" / FINAL / "model.safetensors"))
    conv = [k for k in trained if k.startswith("head_encoder.") and k.endswith("weight")]
    assert conv and all(not torch.allclose(init[k], trained[k]) for k in conv)


def test_training_can_take_the_first_episodes_of_a_grown_dataset(tiny_dataset, tmp_path):
    assert len(Dataset(tiny_dataset, limit=3)) == 3 and len(Dataset(tiny_dataset)) == 4
    train(options(tiny_dataset, tmp_path / "run", steps=2, episodes=3, val_fraction=0.0))
    meta = json.loads((tmp_path / "run" / FINAL / "config.json").read_text())
    assert meta["dataset"]["episodes"] == 3


def test_balanced_grasps_draw_each_kind_equally_however_rare(make_tiny_dataset, tmp_path):
    # One side grasp among four episodes: drawn uniformly it gives a quarter of the samples, balanced a half.
    path = make_tiny_dataset("grasps", episodes=4, grasps=("side", "top", "top", "top"))
    dataset = Dataset(path)
    weights = grasp_balance(dataset, [0, 1, 2, 3])
    assert weights[0] == pytest.approx(3 * weights[1]) and weights[1] == weights[2] == weights[3]

    class Cache:  # the rows drawn are what is tested, not the features read for them
        def open(self, episodes):
            return None

    source = BatchSource(type("M", (), {"config": type("C", (), {"horizon": 4})})(), [0, 1, 2, 3],
                         LowDim.load(dataset, [0, 1, 2, 3]), Cache(), episode_weights=weights)
    assert (source.rows(np.random.default_rng(0), 20000)[:, 0] == 0).mean() == pytest.approx(0.5, abs=0.02)
    train(options(path, tmp_path / "run", steps=2, balance_grasps=True, val_fraction=0.0))
    with pytest.raises(InvalidArgument, match="episode_000000 has none"):
        train(options(make_tiny_dataset("no_kinds"), tmp_path / "run2", steps=2, balance_grasps=True))


def test_table_covers_change_only_the_table_and_keep_its_shading():
    rng = np.random.default_rng(0)
    frames = np.full((2, 24, 32, 3), 237, np.uint8)
    frames[:, :, 16:] = 118  # the right half of the table lies in shadow
    frames[:, 4:8, 4:8] = (200, 40, 40)  # an object
    table = np.ones((2, 24, 32), bool)
    table[:, 4:8, 4:8] = False
    covered = TableCovers(share=1.0, whole=1.0)(frames, table, rng)
    assert np.array_equal(covered[:, 4:8, 4:8], frames[:, 4:8, 4:8]) and np.array_equal(covered[0], covered[1])
    assert not np.array_equal(covered[table], frames[table])
    # Shadow stays shadow: a cover shows at about half its lit brightness where the white table was half as bright.
    lit, shaded = covered[0, 12:, :16].astype(float).mean(), covered[0, 12:, 16:].astype(float).mean()
    assert shaded < 0.75 * lit or lit < 20
    for seed in range(20):  # every family, in random colours, is a valid image; most are not plain
        cover = random_cover(np.random.default_rng(seed), 24, 32)
        assert cover.shape == (3, 24, 32) and 0 <= cover.min() and cover.max() <= 1


def test_a_light_is_one_smooth_positive_field_per_draw():
    light = LightJitter(share=1.0)
    a, b = (light.illumination(np.random.default_rng(seed), 56) for seed in (0, 1))
    assert a.shape == (3, 56, 56) and a.min() > 0 and not torch.allclose(a, b)
    # Smooth: neighbouring pixels differ far less than the field varies across the image.
    assert (a[:, 1:] - a[:, :-1]).abs().max() < 0.25 * (a.max() - a.min())


def _iou(a: torch.Tensor, b: torch.Tensor) -> float:
    a, b = a > 0.5, b > 0.5
    return float((a & b).sum() / (a | b).sum())


def test_perturbed_masks_look_tracked_and_hidden_objects_stay_hidden():
    masks = torch.zeros(64, 1, 56, 56)
    masks[:, :, 20:36, 24:34] = 1.0  # a bottle standing in the middle
    masks[-1] = 0.0  # hidden in the hand: the tracker answers nothing
    out = MaskPerturbation(share=1.0)(masks, torch.Generator().manual_seed(0))
    ious = [_iou(out[i], masks[i]) for i in range(63)]
    assert out[-1].sum() == 0
    # Mistakes of a tracker's size: mostly still the object, rarely the exact mask.
    assert 0.5 < np.mean(ious) < 0.9 and min(ious) > 0.15 and sum(i > 0.99 for i in ious) < 6, ious
    again = MaskPerturbation(share=1.0)(masks, torch.Generator().manual_seed(0))
    assert torch.equal(out, again)  # the run's seed decides
    half = MaskPerturbation(share=0.5)(masks, torch.Generator().manual_seed(1))
    kept = sum(torch.equal(half[i], masks[i]) for i in range(63))
    assert 15 < kept < 48, kept


def test_mask_perturbation_is_a_training_option_with_a_checked_share(tiny_dataset, tmp_path):
    summary = train(options(tiny_dataset, tmp_path / "run", steps=10, mask_perturbation=0.5))
    assert summary["steps"] == 10 and (tmp_path / "run" / FINAL).is_dir()
    with pytest.raises(Exception, match="share must be in"):
        train(options(tiny_dataset, tmp_path / "bad", steps=2, mask_perturbation=1.5))


def test_a_cache_shared_by_two_seeds_keeps_each_seeds_jitter(tmp_path, make_tiny_dataset, tiny_dataset):
    dataset = Dataset(make_tiny_dataset("data", episodes=1))
    encoder = build_encoder(PATCH_DESCRIPTORS)
    caches = [FeatureCache(tmp_path / "cache", dataset, {"head": encoder, "wrist": encoder}, variants=2, seed=s)
              for s in (1, 2)]
    for cache in caches:
        cache.build([0], progress=False)

    def tokens(cache, variant):
        return cache.open([0]).gather("head", np.array([0]), np.array([3]), np.array([variant]))

    clean, first = caches[0].token_path(0, "head", 0), caches[0].token_path(0, "head", 1)
    assert clean == caches[1].token_path(0, "head", 0)  # the recording's tokens are computed once
    assert first != caches[1].token_path(0, "head", 1) and first.is_file()
    assert not torch.allclose(tokens(caches[0], 1).float(), tokens(caches[1], 1).float(), atol=1e-3)
    # A run sharing another seed's variants on purpose (`--aug-seed`) reads exactly them.
    again = FeatureCache(tmp_path / "cache", dataset, {"head": encoder, "wrist": encoder}, variants=2, seed=1)
    assert torch.equal(tokens(again, 1), tokens(caches[0], 1))
    train(options(tiny_dataset, tmp_path / "run", steps=2, seed=3, aug_seed=5))
    drawn = {p.name.split(".")[-2] for p in (tmp_path / "run" / "feature_cache").rglob("*.head.v*.npy")}
    assert drawn == {"v0", "v1s5"}


def test_cached_variants_show_table_covers_when_asked(tmp_path, make_tiny_dataset):
    data = make_tiny_dataset("data", episodes=2, table_masks=True)
    dataset = Dataset(data)
    encoder = build_encoder(PATCH_DESCRIPTORS)
    plain = FeatureCache(tmp_path / "cache", dataset, {"head": encoder, "wrist": encoder}, variants=3)
    covered = FeatureCache(tmp_path / "cache", dataset, {"head": encoder, "wrist": encoder}, variants=3,
                           covers=TableCovers(share=1.0))
    for cache in (plain, covered):
        cache.build([0, 1], progress=False)
    assert "+covers1" in str(covered.token_path(0, "head", 1)) and plain.dirs["head"] != covered.dirs["head"]

    def tokens(cache, variant):
        return cache.open([1]).gather("head", np.array([0]), np.array([5]), np.array([variant]))

    assert torch.equal(tokens(plain, 0), tokens(covered, 0))  # the clean variant stays the recording
    assert not torch.allclose(tokens(plain, 1).float(), tokens(covered, 1).float(), atol=1e-2)
    lit = FeatureCache(tmp_path / "cache", dataset, {"head": encoder, "wrist": encoder}, variants=3,
                       light=LightJitter(share=1.0))
    lit.build([1], progress=False)
    assert lit.dirs["head"].name.endswith("+light1") and torch.equal(tokens(lit, 0), tokens(plain, 0))
    assert not torch.allclose(tokens(plain, 2).float(), tokens(lit, 2).float(), atol=1e-2)
    with pytest.raises(Exception, match="no head_table"):
        FeatureCache(tmp_path / "cache2", Dataset(make_tiny_dataset("plain", episodes=1)),
                     {"head": encoder, "wrist": encoder}, variants=2, covers=TableCovers()).build([0], progress=False)
    with pytest.raises(Exception, match="give --aug-variants"):
        train(options(data, tmp_path / "run", table_covers=0.5, aug_variants=1))


def test_paper_zarr_layout_imports_into_a_dataset(tmp_path):
    rng = np.random.default_rng(0)
    ends = np.array([5, 12])
    n = int(ends[-1])
    root = zarr.open_group(str(tmp_path / "paper.zarr"), mode="w")
    rgbm = rng.integers(0, 255, (n, 24, 32, 4), dtype=np.uint8)
    rgbm[..., 3] = 0
    rgbm[:, 5:10, 5:10, 3] = 255
    for name, arr in {"data/action": rng.normal(size=(n, 13)).astype(np.float32),
                      "data/right_state": rng.normal(size=(n, 13)).astype(np.float32), "data/rgbm": rgbm,
                      "data/right_cam_img": rng.integers(0, 255, (n, 20, 30, 3), dtype=np.uint8),
                      "meta/episode_ends": ends}.items():
        root.create_array(name, shape=arr.shape, dtype=arr.dtype)[...] = arr
    report = import_paper_zarr(tmp_path / "paper.zarr", tmp_path / "out", bgr=True)
    assert report["episodes"] == 2
    ds = Dataset(tmp_path / "out")
    assert [e.steps for e in ds.episodes] == [5, 7]
    assert ds.camera_sizes == {"head": (32, 24), "wrist": (30, 20)}
    step = ds.step(1, 2)  # global step 7
    assert np.array_equal(step["head"], rgbm[7, ..., 2::-1])  # BGR → RGB
    assert step["mask"].sum() == 25
    assert np.allclose(step["action"], root["data/action"][7])
    again = import_paper_zarr(tmp_path / "paper.zarr", tmp_path / "out", bgr=True)
    assert again["new_episodes"] == 0


def test_paper_zarr_without_its_arrays_is_refused(tmp_path):
    zarr.open_group(str(tmp_path / "bad.zarr"), mode="w").create_array("data/action", shape=(3, 13), dtype="f4")
    with pytest.raises(Exception, match="no array 'data/right_state'"):
        import_paper_zarr(tmp_path / "bad.zarr", tmp_path / "out")


@pytest.mark.slow
def test_torchrun_trains_with_two_gloo_processes(tiny_dataset, tmp_path):
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node", "2",
           "-m", "services.cli.train_command", "train", "--preset", "cpu", "--data", str(tiny_dataset),
           "--out", str(tmp_path / "ddp"), "--steps", "4", "--batch-size", "4", "--warmup-steps", "1",
           "--checkpoint-every", "2", "--val-every", "2", "--val-samples", "8", "--threads", "1",
           "--no-progress", "--overrides", TINY]
    done = subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    meta = json.loads((tmp_path / "ddp" / FINAL / "config.json").read_text())
    assert meta["training"]["world"] == 2 and meta["training"]["step"] == 4


def test_a_dataset_recorded_again_in_place_does_not_read_the_old_recordings_tokens(tmp_path):
    # Same directory, same collection settings (same recipe), same keys and lengths: only the content differs.
    from tests.services.conftest import write_tiny_dataset

    path, cache_root = tmp_path / "data", tmp_path / "cache"
    write_tiny_dataset(path, episodes=2, seed=0)
    encoder = build_encoder(PATCH_DESCRIPTORS)
    FeatureCache(cache_root, Dataset(path), {"head": encoder, "wrist": encoder}).build([0, 1], progress=False)
    shutil.rmtree(path)
    write_tiny_dataset(path, episodes=2, seed=1)
    manifest = json.loads((path / "manifest.json").read_text())
    manifest["collection"] = {"test": 0}
    (path / "manifest.json").write_text(json.dumps(manifest))
    dataset = Dataset(path)
    cache = FeatureCache(cache_root, dataset, {"head": encoder, "wrist": encoder})
    cache.build([0, 1], progress=False)
    cached = cache.open([1]).gather("head", np.array([0]), np.array([5]), np.array([0]))
    with torch.inference_mode():
        want = encoder(to_pixels(np.asarray(dataset.episode(1).head[5])[None], encoder.spec.input_size))
    assert torch.allclose(cached.float(), want, atol=1e-2)


def test_several_datasets_train_as_one(tiny_dataset, make_tiny_dataset, tmp_path):
    other = make_tiny_dataset("corrections", episodes=2, seed=5)
    cache = tmp_path / "cache"
    train(options(tiny_dataset, tmp_path / "alone", steps=2, val_fraction=0.0, cache_dir=str(cache)))
    before = {p: p.stat().st_mtime_ns for p in cache.rglob("*.npy")}
    train(options((str(tiny_dataset), str(other)), tmp_path / "run", steps=2, val_fraction=0.0, cache_dir=str(cache)))
    new = set(cache.rglob("*.npy")) - set(before)
    # The first dataset's files are read as they are, only the second's are computed.
    assert all(p.stat().st_mtime_ns == m for p, m in before.items())
    assert len(new) == 2 * len(before) // len(Dataset(tiny_dataset))
    meta = json.loads((tmp_path / "run" / FINAL / "config.json").read_text())
    assert meta["dataset"]["episodes"] == len(Dataset(tiny_dataset)) + 2
    assert meta["dataset"]["path"] == [str(Path(tiny_dataset).resolve()), str(other.resolve())]
