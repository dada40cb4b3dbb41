"""Assembly of the features service: settings → encoders → gRPC parts."""

from __future__ import annotations

from dexgrasp_client.features import FeaturesClient
from services.common.process import ServiceParts

from .extractor import FeatureExtractor
from .grpc_service import SERVICE_NAMES, add_to_server
from .settings import FeaturesSettings as Settings

__all__ = ["Settings", "build", "build_core", "client"]


def build_core(settings: Settings) -> FeatureExtractor:
    return FeatureExtractor({"head": settings.head_encoder, "wrist": settings.wrist_encoder},
                            input_size=settings.input_size or None, device=settings.device, dtype=settings.dtype,
                            max_batch=settings.max_batch)


def build(settings: Settings) -> ServiceParts:
    extractor = build_core(settings)
    return ServiceParts(title="dexgrasp features", grpc_names=SERVICE_NAMES,
                        add_servicers=lambda server: add_to_server(server, extractor), close=extractor.close)


def client(target: str, *, token: str | None = None) -> FeaturesClient:
    return FeaturesClient(target, token=token)
