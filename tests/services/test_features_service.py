"""The features service: encoders behind one interface (tiny random DINOv2 loaded like real weights), and the
same cases on the core in-process and on the client against a served instance."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from dexgrasp_client.errors import InvalidArgument, NotFound
from services.common.process import RunningService
from services.controller.policy import DiffusionPolicy, PolicyBatch
from services.controller.presets import preset
from services.features.encoders import PATCH_DESCRIPTORS, PATCH_DESCRIPTORS_FINE, build_encoder, encoder_spec, to_pixels
from services.features.service import Settings, build, build_core

TINY_DINO_INPUT = 56  # 4×4 patches of 14 px


@pytest.fixture(scope="module")
def tiny_dinov2(tmp_path_factory):
    from transformers import Dinov2Config, Dinov2Model

    torch.manual_seed(0)
    config = Dinov2Config(hidden_size=32, num_hidden_layers=2, num_attention_heads=2, intermediate_size=64,
                          image_size=TINY_DINO_INPUT, patch_size=14)
    path = tmp_path_factory.mktemp("dinov2") / "tiny-dinov2"
    Dinov2Model(config).eval().save_pretrained(path)
    return path


def test_tiny_dinov2_loads_through_the_users_path_and_gives_patch_tokens(tiny_dinov2):
    from transformers import Dinov2Model

    encoder_id = f"dinov2:{tiny_dinov2}"
    spec = encoder_spec(encoder_id, TINY_DINO_INPUT)
    assert (spec.num_tokens, spec.token_dim, spec.backend) == (16, 32, "dinov2")
    encoder = build_encoder(encoder_id, input_size=TINY_DINO_INPUT)
    images = np.random.default_rng(0).integers(0, 255, (3, 48, 64, 3), dtype=np.uint8)
    tokens = encoder.encode(images)
    assert tokens.shape == (3, 16, 32) and tokens.dtype == torch.float16
    # Same numbers as the model itself on ImageNet-normalised input, CLS dropped.
    ref = Dinov2Model.from_pretrained(tiny_dinov2).eval()
    x = to_pixels(images, TINY_DINO_INPUT)
    mean, std = torch.tensor([0.485, 0.456, 0.406]).view(1, 3, 1, 1), torch.tensor([0.229, 0.224, 0.225]).view(1, 3, 1, 1)
    with torch.no_grad():
        want = ref(pixel_values=(x - mean) / std).last_hidden_state[:, 1:]
    assert torch.allclose(tokens.float(), want, atol=2e-2)


def test_missing_dinov2_weights_say_where_they_were_looked_for(tmp_path):
    with pytest.raises(NotFound, match="not a directory with config.json"):
        encoder_spec(f"dinov2:{tmp_path / 'nowhere'}")


def test_controller_runs_on_dinov2_features(tiny_dinov2):
    config = preset("cpu", hidden=32, layers=1, heads=2, horizon=8, execute_steps=4, mask_vit_layers=1,
                    mask_vit_heads=4, inference_steps=2, image_size=TINY_DINO_INPUT,
                    head_encoder=f"dinov2:{tiny_dinov2}", wrist_encoder=f"dinov2:{tiny_dinov2}")
    policy = DiffusionPolicy.from_config(config, camera_sizes={"head": (64, 48), "wrist": (64, 48)})
    batch = PolicyBatch(head=np.zeros((1, 48, 64, 3), np.uint8), wrist=np.zeros((1, 48, 64, 3), np.uint8),
                        state=np.zeros((1, 13)), mask=np.ones((1, 48, 64), bool), seeds=[0])
    actions, _ = policy.predict(batch)
    assert actions.shape == (1, 8, 13)


@pytest.mark.parametrize("encoder_id, tokens", [(PATCH_DESCRIPTORS, 49), (PATCH_DESCRIPTORS_FINE, 196)])
def test_patch_descriptors_are_invariant_to_a_global_brightness_change(encoder_id, tokens):
    encoder = build_encoder(encoder_id)
    assert encoder.spec.patch_size == 16  # the finer grid reads the same patches of a larger image
    rng = np.random.default_rng(0)
    image = rng.integers(40, 160, (1, 240, 320, 3)).astype(np.uint8)
    brighter = np.clip(image.astype(np.float32) * 1.4, 0, 255).astype(np.uint8)
    other = rng.integers(40, 160, (1, 240, 320, 3)).astype(np.uint8)
    a, b, c = (encoder.encode(x).float() for x in (image, brighter, other))
    assert a.shape == (1, tokens, encoder.spec.token_dim)
    assert (a - b).norm() < 0.25 * (a - c).norm()


@pytest.fixture(scope="module", params=["core", "grpc"])
def features(request):
    settings = Settings(grpc_port=0, max_batch=4)
    if request.param == "core":
        core = build_core(settings)
        yield core
        core.close()
        return
    from services.features.service import client

    running = RunningService(settings, build(settings))
    api = client(running.grpc_target)
    yield api
    api.close()
    running.stop()


def test_describe_lists_both_encoders(features):
    info = {e.name: e for e in features.describe()}
    assert sorted(info) == ["head", "wrist"]
    assert (info["head"].num_tokens, info["head"].token_dim, info["head"].dtype) == (49, 36, "float16")


def test_encode_batches_several_images(features):
    images = np.random.default_rng(0).integers(0, 255, (3, 48, 64, 3), dtype=np.uint8)
    tokens, timing = features.encode("head", images)
    assert tokens.shape == (3, 49, 36) and tokens.dtype == np.float16
    single, _ = features.encode("head", images[1:2])
    assert np.allclose(tokens[1], single[0], atol=1e-3)
    assert timing.total_ms >= timing.features_ms > 0


def test_bad_requests_are_refused_and_the_service_keeps_serving(features):
    images = np.zeros((2, 24, 32, 3), np.uint8)
    with pytest.raises(NotFound, match="available: \\['head', 'wrist'\\]"):
        features.encode("left", images)
    with pytest.raises(InvalidArgument, match="limit is 4"):
        features.encode("head", np.zeros((5, 24, 32, 3), np.uint8))
    with pytest.raises(InvalidArgument, match="share a size"):
        features.encode("wrist", [np.zeros((24, 32, 3), np.uint8), np.zeros((20, 32, 3), np.uint8)])
    tokens, _ = features.encode("wrist", images)
    assert tokens.shape[0] == 2
