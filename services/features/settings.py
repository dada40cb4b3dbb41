"""Settings of the features service (env DEXGRASP_FEATURES_*, or the `features:` section of DEXGRASP_CONFIG)."""

from __future__ import annotations

from typing import ClassVar, Literal

from services.common.settings import ServiceSettings

from .encoders import PATCH_DESCRIPTORS


class FeaturesSettings(ServiceSettings):
    service_name: ClassVar[str] = "features"
    grpc_port: int = 50054
    http_port: int = 8054  # /healthz and /metrics

    # Encoder ids (services.features.encoders): the paper's are dinov2-vitb14 (head) and dinov2-vitl14 (wrist),
    # or dinov2:/path/to/a/save_pretrained/directory.
    head_encoder: str = PATCH_DESCRIPTORS
    wrist_encoder: str = PATCH_DESCRIPTORS
    input_size: int = 0  # 0: the encoder's own (518 for DINOv2)
    device: str = "cpu"
    dtype: Literal["float16", "bfloat16"] = "float16"  # of the tokens on the wire (and of DINOv2 on a GPU)
    max_batch: int = 16  # images per Encode call
