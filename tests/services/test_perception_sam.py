"""The SAM backend through its real loading and inference path, with a tiny randomly initialised model.

Random weights segment nothing useful, so these check the plumbing — loading from a local directory, the box
prompt, multimask output reduced to the best-scoring mask at the image's size — not quality.
"""

import numpy as np
import pytest

pytest.importorskip("transformers")

from services.perception import service as perception_service  # noqa: E402


@pytest.fixture(scope="module")
def sam_dir(tmp_path_factory):
    import torch
    from transformers import SamConfig, SamModel, SamProcessor
    from transformers.models.sam import SamImageProcessorPil

    torch.manual_seed(0)
    config = SamConfig(
        vision_config=dict(hidden_size=32, num_hidden_layers=2, num_attention_heads=2, output_channels=32,
                           global_attn_indexes=[1], window_size=4, mlp_dim=64, num_pos_feats=16),
        prompt_encoder_config=dict(hidden_size=32),
        mask_decoder_config=dict(hidden_size=32, mlp_dim=64, num_attention_heads=2, iou_head_hidden_dim=32))
    path = tmp_path_factory.mktemp("sam")
    SamModel(config).save_pretrained(path)
    SamProcessor(image_processor=SamImageProcessorPil()).save_pretrained(path)
    return path


def test_sam_segments_through_the_core(sam_dir):
    core = perception_service.build_core(perception_service.Settings(segmenter="sam", sam_model_dir=sam_dir))
    image = np.random.default_rng(0).integers(0, 255, (120, 160, 3), dtype=np.uint8)
    result = core.segment(image, [20, 30, 90, 100])
    assert result.backend == "sam" and result.mask.shape == (120, 160) and result.mask.dtype == bool
    assert 0.0 <= result.score <= 1.0


def test_sam_refuses_a_directory_without_a_model(tmp_path):
    from dexgrasp_client.errors import FailedPrecondition

    with pytest.raises(FailedPrecondition, match="save_pretrained"):
        perception_service.build_core(perception_service.Settings(segmenter="sam", sam_model_dir=tmp_path))
