"""The controller's ML core: presets, DiT with K/V reuse, diffusion, normaliser, checkpoints, policy validation."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from dexgrasp_client.errors import FailedPrecondition, InvalidArgument
from services.controller.checkpoint import CONFIG_FILE, WEIGHTS_FILE, flatten_optimizer, unflatten_optimizer
from services.controller.diffusion import immiscible_noise, initial_noise, make_scheduler, sample
from services.controller.model import DiT, mask_geometry, sinusoidal, TIMESTEP_FREQUENCIES
from services.controller.normalizer import Normalizer
from services.controller.policy import DiffusionPolicy, PolicyBatch, build_model
from services.controller.presets import PRESETS, preset

PAPER_TRAINABLE = 163e6
TINY = dict(hidden=32, layers=2, heads=2, horizon=8, execute_steps=4, mask_vit_layers=1, mask_vit_heads=4,
            inference_steps=4)


def tiny_config(**changes):
    return preset("cpu", **{**TINY, **changes})


def test_paper_preset_has_the_papers_trainable_parameter_count():
    with torch.device("meta"):
        model = build_model(PRESETS["paper"])
    count = model.trainable_parameters()
    assert abs(count - PAPER_TRAINABLE) / PAPER_TRAINABLE < 0.10, count
    # The frozen DINOv2 encoders are not part of the controller's trainable weights.
    assert model.head_encoder is None and model.wrist_encoder is None


def test_paper_preset_matches_the_papers_table():
    c = PRESETS["paper"]
    assert (c.hidden, c.layers, c.heads, c.horizon, c.action_dim, c.image_size) == (1024, 12, 8, 64, 13, 518)
    assert (c.train_steps, c.inference_steps, c.beta_schedule, c.execute_steps) == (50, 16, "squaredcos_cap_v2", 6)
    assert (c.beta_start, c.beta_end, c.clip_sample, c.set_alpha_to_one, c.steps_offset) == (1e-4, 0.02, True, True, 0)
    scheduler = make_scheduler(c)
    assert scheduler.config.num_train_timesteps == 50 and scheduler.config.prediction_type == "epsilon"
    assert c.action_frame == "absolute" and c.noise_scale == 1.0


def test_cpu_presets_differ_from_the_paper_only_where_measured():
    paper = PRESETS["paper"].to_json()
    for name in ("cpu", "cpu-trainable"):
        c = PRESETS[name]
        assert (c.horizon, c.action_frame, c.prediction_type) == (32, "state-relative", "v_prediction")
        assert (c.attn_dropout, c.summary_token) == (0.0, True)
        same = ("train_steps", "beta_schedule", "beta_start", "beta_end", "clip_sample",
                "set_alpha_to_one", "steps_offset", "execute_steps", "control_hz", "action_dim", "state_dim")
        assert {k: c.to_json()[k] for k in same} == {k: paper[k] for k in same}
    assert (PRESETS["cpu"].noise_scale, PRESETS["cpu-trainable"].noise_scale) == (0.5, 1.0)  # as measured
    assert (PRESETS["cpu"].inference_steps, PRESETS["cpu-trainable"].inference_steps) == (25, 16)  # likewise
    with pytest.raises(InvalidArgument, match="prediction_type 'sample'"):
        preset("cpu", prediction_type="sample")


def test_summary_token_sees_every_patch_where_it_is():
    torch.manual_seed(0)
    model = build_model(tiny_config()).eval()
    spec = model.head_spec
    head, wrist = torch.randn(1, spec.num_tokens, spec.token_dim), torch.randn(1, spec.num_tokens, spec.token_dim)
    mask, state = torch.zeros(1, 1, spec.input_size, spec.input_size), torch.zeros(1, 13)
    tokens = model.observation(head, wrist, mask, state)
    assert tokens.shape[1] == 2 * spec.num_tokens + 2  # head, wrist, state, summary
    p = spec.patch_size
    moved = []
    for corner in ((0, 0), (spec.input_size - p, spec.input_size - p)):  # the same blob on two patches
        m = mask.clone()
        m[..., corner[0]:corner[0] + p, corner[1]:corner[1] + p] = 1.0
        moved.append(model.observation(head, wrist, m, state)[0, -1])
    assert not torch.allclose(moved[0], moved[1])
    assert not torch.allclose(moved[0], tokens[0, -1])
    with torch.device("meta"), pytest.raises(ValueError, match="summary_token"):
        build_model(PRESETS["paper"].replace(summary_token=True))  # DINOv2's 1369 × 768 tokens: refused


def test_mask_geometry_is_where_the_mask_lies_in_image_coordinates():
    mask = torch.zeros(2, 1, 100, 100)
    mask[0, 0, 10:30, 50:90] = 1.0  # rows 10..29, columns 50..89
    present, cx, cy, sx, sy, sxy, x0, x1, y0, y1, size = mask_geometry(mask)[0].tolist()
    assert present == 1.0 and sxy == pytest.approx(0.0, abs=1e-6)
    assert (cx, cy) == (pytest.approx(0.4), pytest.approx(-0.6))
    assert (x0, x1, y0, y1) == (pytest.approx(0.01), pytest.approx(0.79), pytest.approx(-0.79), pytest.approx(-0.41))
    assert sx / sy == pytest.approx(2.0, rel=0.01)  # twice as wide as tall
    assert size == pytest.approx(5.0 * (800 / 100 ** 2) ** 0.5)
    assert torch.equal(mask_geometry(mask)[1], torch.zeros(11))  # nothing to grasp seen: no place


def test_mask_geometry_moves_the_state_token_from_a_zero_start():
    torch.manual_seed(0)
    plain, placed = build_model(tiny_config()).eval(), build_model(tiny_config(mask_geometry=True)).eval()
    own = placed.state_dict()
    placed.load_state_dict({**own, **plain.state_dict()})
    spec = plain.head_spec
    head, wrist = torch.randn(1, spec.num_tokens, spec.token_dim), torch.randn(1, spec.num_tokens, spec.token_dim)
    mask, state = torch.zeros(1, 1, spec.input_size, spec.input_size), torch.zeros(1, 13)
    mask[..., 20:40, 30:60] = 1.0
    assert torch.equal(plain.observation(head, wrist, mask, state), placed.observation(head, wrist, mask, state))
    torch.nn.init.normal_(placed.observation.geometry_mlp[-1].weight)
    tokens = placed.observation(head, wrist, mask, state)
    moved = placed.observation(head, wrist, torch.roll(mask, 8, dims=-1), state)
    assert not torch.allclose(tokens[0, -2:], moved[0, -2:])  # state and summary tokens see the shift


def test_denoising_step_counts_that_would_start_from_too_little_noise_are_refused():
    for steps in (16, 25, 50):
        first = make_scheduler(PRESETS["cpu"].replace(inference_steps=steps))
        first.set_timesteps(steps)
        assert int(first.timesteps[0]) >= 45, "the accepted counts start sampling near the noisy end"
    with pytest.raises(InvalidArgument, match=r"inference_steps 32: DDIM would start at timestep 31 of 49.*16, 24, 25"):
        PRESETS["cpu"].replace(inference_steps=32)


def test_unknown_preset_suggests_the_nearest():
    with pytest.raises(InvalidArgument, match="did you mean 'paper'"):
        preset("papr")


def _reference_eps(dit: DiT, noisy, t, observation):
    """The DiT without any cache: each block's K/V from the full condition [obs | timestep token] every call."""
    t_token = dit.time_mlp(sinusoidal(t, TIMESTEP_FREQUENCIES))[:, None]
    condition = dit.condition_norm(torch.cat([observation, t_token], dim=1))
    x = dit.action_in(noisy) + dit.action_pos
    for block in dit.blocks:
        k, v = block.cross_attn.keys_values(condition)
        x = block(x, k, v)
    return dit.action_out(dit.final_norm(x))


def test_dit_with_kv_reuse_equals_recomputing_the_condition_every_step():
    torch.manual_seed(0)
    config = tiny_config()
    dit = DiT(config).eval()
    torch.nn.init.normal_(dit.action_out.weight, std=0.1)  # zero-init output would make every path agree
    observation = torch.randn(3, 11, config.hidden)
    noise = torch.randn(3, config.horizon, config.action_dim)
    scheduler = make_scheduler(config)
    with torch.no_grad():
        cached = sample(dit, observation, scheduler, noise, config.inference_steps)
        scheduler.set_timesteps(config.inference_steps)
        x = noise
        for t in scheduler.timesteps:
            x = scheduler.step(_reference_eps(dit, x, t.expand(3), observation), t, x).prev_sample
    assert torch.allclose(cached, x, atol=1e-5)
    # Training path (gradients on) agrees too.
    t = torch.tensor([3, 10, 40])
    assert torch.allclose(dit(noise, t, observation), _reference_eps(dit, noise, t, observation), atol=1e-5)


def test_immiscible_assignment_reduces_the_total_data_noise_distance():
    g = torch.Generator().manual_seed(0)
    data = torch.randn(16, 8, 13, generator=g) + 2.0 * torch.randn(16, 1, 1, generator=g)
    noise = torch.randn(16, 8, 13, generator=g)
    assigned = immiscible_noise(data, noise)
    before = ((data - noise) ** 2).sum()
    after = ((data - assigned) ** 2).sum()
    assert after < before
    # Only the pairing changes: the same noise draws, permuted.
    order = torch.cdist(assigned.flatten(1), noise.flatten(1)).argmin(1)
    assert sorted(order.tolist()) == list(range(16))
    assert torch.equal(assigned, noise[order])


def test_initial_noise_of_a_seeded_sample_does_not_depend_on_its_batch():
    a = initial_noise(1, 8, 13, [7])
    b = initial_noise(3, 8, 13, [1, 7, None])
    assert torch.equal(a[0], b[1])


def test_normaliser_fitted_on_data_maps_its_range_to_minus_one_one():
    rng = np.random.default_rng(0)
    actions = rng.normal(size=(500, 1, 13)) * np.arange(1, 14)
    actions[..., 4] = 0.3  # a joint that never moves
    states = rng.uniform(-2, 2, size=(500, 13))
    norm = Normalizer.fit([actions[:200], actions[200:]], [states[:200], states[200:]])
    x = norm.action.normalise(torch.as_tensor(actions[:, 0]))
    assert torch.allclose(x.min(0).values[[0, 1, 12]], torch.tensor(-1.0, dtype=x.dtype))
    assert torch.allclose(x.max(0).values[[0, 1, 12]], torch.tensor(1.0, dtype=x.dtype))
    assert torch.allclose(x[:, 4], torch.zeros(500, dtype=x.dtype))
    assert np.allclose(norm.action.denormalise(x).numpy(), actions[:, 0])
    again = Normalizer.from_json(json.loads(json.dumps(norm.to_json())), 13, 13)
    assert np.array_equal(again.state.low, norm.state.low)
    with pytest.raises(InvalidArgument, match="NaN"):
        Normalizer.fit([np.full((3, 1, 13), np.nan)], [states[:3]])


def test_state_relative_normaliser_encodes_the_motion_from_the_state():
    rng = np.random.default_rng(1)
    states = rng.uniform(-2, 2, size=(40, 13))
    chunks = states[:, None] + np.linspace(0, 0.5, 8)[None, :, None] * rng.uniform(-1, 1, size=(40, 1, 13))
    norm = Normalizer.fit([chunks], [states], "state-relative")
    c, s = torch.as_tensor(chunks), torch.as_tensor(states)
    x = norm.encode_actions(c, s)
    assert x.min() >= -1 - 1e-9 and x.max() <= 1 + 1e-9
    # Holding still is the same normalised chunk whatever the state: the network need not copy the state.
    hold_a, hold_b = (norm.encode_actions(v[:, None].repeat(1, 8, 1), v) for v in (s[:1], s[1:2]))
    assert torch.allclose(hold_a, hold_b)
    assert np.allclose(norm.decode_actions(x, s).numpy(), chunks)
    # One range per chunk step: the next step's small motion fills [-1, 1] as the last step's large one does.
    assert norm.action.low.shape == (8, 13)
    for step in (1, 7):
        assert torch.allclose(x[:, step].abs().amax(0), torch.ones(13, dtype=x.dtype))
    again = Normalizer.from_json(json.loads(json.dumps(norm.to_json())), 13, 13, horizon=8)
    assert again.action_frame == "state-relative" and np.array_equal(again.action.high, norm.action.high)
    with pytest.raises(InvalidArgument, match=r"\(8, 13\)"):
        Normalizer.from_json(norm.to_json(), 13, 13)  # per-step ranges need the horizon to be checked
    with pytest.raises(InvalidArgument, match="action frame"):
        Normalizer.fit([chunks], [states], "joint-deltas")


def _batch(policy: DiffusionPolicy, n: int = 2, seeds=(3, 4)) -> PolicyBatch:
    w, h = policy.info().image_sizes["head"]
    rng = np.random.default_rng(1)
    mask = np.zeros((n, h, w), bool)
    mask[:, h // 4: h // 2, w // 4: w // 2] = True
    return PolicyBatch(head=rng.integers(0, 255, (n, h, w, 3), dtype=np.uint8),
                       wrist=rng.integers(0, 255, (n, h, w, 3), dtype=np.uint8),
                       state=rng.uniform(-1, 1, (n, 13)), mask=mask, seeds=list(seeds))


@pytest.fixture(scope="module")
def tiny_policy():
    return DiffusionPolicy.from_config(tiny_config(), camera_sizes={"head": (64, 48), "wrist": (64, 48)})


def test_predict_returns_a_chunk_per_sample_with_timing(tiny_policy):
    actions, timing = tiny_policy.predict(_batch(tiny_policy))
    assert actions.shape == (2, 8, 13) and actions.dtype == np.float32 and np.isfinite(actions).all()
    assert set(timing) == {"preprocess", "features", "inference"} and all(v >= 0 for v in timing.values())
    again, _ = tiny_policy.predict(_batch(tiny_policy))
    assert np.array_equal(actions, again)  # seeded samples are reproducible


def test_noise_scale_draws_chunks_nearer_the_mode(tiny_policy):
    one = _batch(tiny_policy, n=1)
    twice = PolicyBatch(*(np.concatenate([a, a]) for a in (one.head, one.wrist, one.state, one.mask)), seeds=[3, 4])

    def spread(policy):  # how far two seeds' chunks of the same observation lie apart
        actions, _ = policy.predict(twice)
        return float(np.abs(actions[0] - actions[1]).mean())

    scaled = DiffusionPolicy(tiny_policy.model, tiny_policy.normalizer, camera_sizes=tiny_policy.camera_sizes,
                             joint_names=tiny_policy.joint_names, model_id="scaled")
    spreads = []
    for scale in (1.0, 0.5, 0.0):
        scaled.config = tiny_policy.config.replace(noise_scale=scale)
        assert scaled.info().noise_scale == scale
        spreads.append(spread(scaled))
    # No starting noise: DDIM (η = 0) gives one chunk whatever the seed.
    assert spreads[0] > spreads[1] > spreads[2] == 0.0
    with pytest.raises(InvalidArgument, match="noise_scale 1.5 must be in 0..1"):
        tiny_config(noise_scale=1.5)


def test_checkpoint_round_trip_is_safetensors_and_json(tiny_policy, tmp_path):
    tiny_policy.save(tmp_path / "ckpt", training={"step": 5})
    assert sorted(p.name for p in (tmp_path / "ckpt").iterdir()) == [CONFIG_FILE, WEIGHTS_FILE]
    loaded = DiffusionPolicy.from_checkpoint(tmp_path / "ckpt")
    assert loaded.info() == tiny_policy.info()
    a, _ = tiny_policy.predict(_batch(tiny_policy))
    b, _ = loaded.predict(_batch(loaded))
    assert np.allclose(a, b, atol=1e-6)
    raw = (tmp_path / "ckpt" / WEIGHTS_FILE).read_bytes()
    assert not raw.startswith(b"\x80")  # not a pickle


def test_checkpoint_that_does_not_match_its_model_names_the_mismatch(tiny_policy, tmp_path):
    path = tiny_policy.save(tmp_path / "ckpt")
    data = json.loads((path / CONFIG_FILE).read_text())
    data["config"]["hidden"] = 64
    (path / CONFIG_FILE).write_text(json.dumps(data))
    with pytest.raises(FailedPrecondition, match=r"shape mismatches \(dit\.|checkpoint \[\d+.*\] vs model"):
        DiffusionPolicy.from_checkpoint(path)
    data["config"]["hidden"] = 32
    data["config"]["layers"] = 3
    (path / CONFIG_FILE).write_text(json.dumps(data))
    with pytest.raises(FailedPrecondition, match=r"missing from the checkpoint \(dit\.blocks\.2\."):
        DiffusionPolicy.from_checkpoint(path)
    data["config"]["bogus"] = 1
    (path / CONFIG_FILE).write_text(json.dumps(data))
    with pytest.raises(InvalidArgument, match="unknown fields \\['bogus'\\]"):
        DiffusionPolicy.from_checkpoint(path)


def test_checkpoints_of_one_model_average_weight_by_weight_and_others_are_refused(tiny_policy, tmp_path):
    from services.controller.checkpoint import read_weights
    from services.controller.training import average

    a = tiny_policy.save(tmp_path / "a")
    other = DiffusionPolicy.from_config(tiny_config(), camera_sizes=tiny_policy.camera_sizes)  # new random weights
    other.normalizer = tiny_policy.normalizer
    b = other.save(tmp_path / "b")
    soup = average([a, b], tmp_path / "soup", [0.25, 0.75])
    wa, wb, ws = read_weights(a), read_weights(b), read_weights(soup)
    assert all(torch.allclose(ws[k], 0.25 * wa[k] + 0.75 * wb[k], atol=1e-6) for k in wa)
    loaded = DiffusionPolicy.from_checkpoint(soup)  # loads and predicts as a model of the same shape
    assert loaded.info().model_id.startswith("avg-") and loaded.predict(_batch(loaded))[0].shape == (2, 8, 13)
    with pytest.raises(InvalidArgument, match="summing to 1"):
        average([a, b], tmp_path / "bad", [0.5, 0.6])
    wider = DiffusionPolicy.from_config(tiny_config(hidden=64), camera_sizes=tiny_policy.camera_sizes)
    with pytest.raises(FailedPrecondition, match="is not the model of .*hidden: 32 vs 64"):
        average([a, wider.save(tmp_path / "wider")], tmp_path / "bad")


@pytest.mark.parametrize("change, message", [
    (lambda b: setattr(b, "head", b.head[:, :-1]), "head: expected 64×48"),
    (lambda b: setattr(b, "wrist", b.wrist.astype(np.float32)), "wrist: expected dtype uint8"),
    (lambda b: setattr(b, "mask", b.mask[:, :, :-2]), "mask: expected the head image's size 64×48"),
    (lambda b: setattr(b, "state", b.state[:, :12]), "state: expected 13 values"),
    (lambda b: b.state.__setitem__((0, 3), np.nan), "state: contains NaN"),
    (lambda b: setattr(b, "mask", b.mask[:1]), "batch sizes differ"),
])
def test_bad_input_is_refused_with_a_message(tiny_policy, change, message):
    batch = _batch(tiny_policy)
    change(batch)
    with pytest.raises(InvalidArgument, match=message):
        tiny_policy.predict(batch)


def test_optimizer_state_round_trips_without_pickle():
    p = torch.nn.Parameter(torch.randn(4, 3))
    opt = torch.optim.AdamW([p], lr=1e-3)
    p.sum().backward()
    opt.step()
    tensors, meta = flatten_optimizer(opt.state_dict())
    restored = unflatten_optimizer(tensors, json.loads(json.dumps(meta)))
    fresh = torch.optim.AdamW([torch.nn.Parameter(p.detach().clone())], lr=1e-3)
    fresh.load_state_dict(restored)
    assert torch.equal(fresh.state_dict()["state"][0]["exp_avg"], opt.state_dict()["state"][0]["exp_avg"])


ML_CORE = ("augment", "checkpoint", "data", "diffusion", "feature_cache", "importers", "model", "normalizer",
           "policy", "presets", "training")


def test_controller_ml_core_reads_datasets_but_never_imports_the_emulator():
    import ast
    from pathlib import Path

    root = Path(__file__).resolve().parents[2] / "services" / "controller"
    offenders = {}
    for path in (root / f"{name}.py" for name in ML_CORE):
        for node in ast.walk(ast.parse(path.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module] if isinstance(node, ast.ImportFrom) and node.module else [])
            bad = [n for n in names if n.startswith("sim_robot") and n != "sim_robot.dataset"]
            if bad:
                offenders[path.name] = bad
    assert not offenders
