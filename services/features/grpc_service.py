"""gRPC adapter of the features service: protobuf in, `FeatureExtractor` call, protobuf out — nothing else."""

from __future__ import annotations

import grpc

from dexgrasp_client import codec
from dexgrasp_client.features import encode_tokens
from dexgrasp_client.v1 import features_pb2 as pb
from dexgrasp_client.v1 import features_pb2_grpc

from .extractor import FeatureExtractor

SERVICE_NAMES = (pb.DESCRIPTOR.services_by_name["FeaturesService"].full_name,)


class FeaturesServicer(features_pb2_grpc.FeaturesServiceServicer):
    def __init__(self, extractor: FeatureExtractor) -> None:
        self.extractor = extractor

    def Describe(self, request, context):
        return pb.FeaturesDescription(encoders=[e.to_proto() for e in self.extractor.describe()])

    def Encode(self, request, context):
        images = [codec.decode_image(im, f"images[{i}]") for i, im in enumerate(request.images)]
        tokens, timing = self.extractor.encode(request.encoder, images)
        return pb.EncodeReply(tokens=encode_tokens(tokens, self.extractor.dtype), timing=timing.to_proto())


def add_to_server(server: grpc.Server, extractor: FeatureExtractor) -> None:
    features_pb2_grpc.add_FeaturesServiceServicer_to_server(FeaturesServicer(extractor), server)
