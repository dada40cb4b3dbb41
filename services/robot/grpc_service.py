"""gRPC adapter of the robot driver: protobuf in, `RobotDriver` call, protobuf out — nothing else."""

from __future__ import annotations

import grpc

from dexgrasp_client import codec
from dexgrasp_client.robot import Move
from dexgrasp_client.v1 import robot_pb2 as pb
from dexgrasp_client.v1 import robot_pb2_grpc

from .driver import RobotDriver

SERVICE_NAMES = (pb.DESCRIPTOR.services_by_name["RobotService"].full_name,)


class RobotServicer(robot_pb2_grpc.RobotServiceServicer):
    def __init__(self, driver: RobotDriver) -> None:
        self.driver = driver

    def Describe(self, request, context):
        return self.driver.describe().to_proto()

    def Observe(self, request, context):
        return self.driver.observe(request.include_images, request.include_robot_mask).to_proto(request.encoding)

    def StreamObservations(self, request, context):
        for obs in self.driver.stream_observations(request.rate_hz, request.include_images, request.max_count,
                                                   request.include_robot_mask):
            if not context.is_active():
                return
            yield obs.to_proto(request.encoding)

    def ExecuteChunk(self, request, context):
        actions = codec.decode_tensor(request.actions, "actions", allow_nonfinite=True)
        return self.driver.execute_chunk(request.lease_id, actions, request.max_steps,
                                         request.return_observation).to_proto()

    def AcquireControl(self, request, context):
        lease = self.driver.acquire_control(request.client_name, request.watchdog_s)
        return pb.ControlLease(lease_id=lease.lease_id, client_name=lease.client_name, watchdog_s=lease.watchdog_s)

    def ReleaseControl(self, request, context):
        self.driver.release_control(request.lease_id)
        return pb.ReleaseControlReply()

    def Reset(self, request, context):
        obs = self.driver.reset(request.seed, request.clear_estop, request.reload_scene, request.lease_id)
        return pb.ResetReply(observation=obs.to_proto())

    def Place(self, request, context):
        return pb.PlaceReply(observation=self.driver.place(request.lease_id).to_proto())

    def EStop(self, request, context):
        return pb.EStopReply(latched=self.driver.estop(request.reason))

    def LoadScene(self, request, context):
        result = self.driver.load_scene(request.scene_json, request.seed, request.lease_id)
        return pb.LoadSceneReply(scene_id=result.scene_id, object_names=result.object_names,
                                 observation=result.observation.to_proto())

    def GetGroundTruth(self, request, context):
        return self.driver.ground_truth(request.include_masks).to_proto()

    def Disturb(self, request, context):
        kind = request.WhichOneof("kind")
        move = None
        if kind == "move_object":
            m = request.move_object
            move = Move(m.name, m.dx, m.dy, m.dyaw)
        return pb.DisturbReply(ground_truth=self.driver.disturb(move, kind == "drop_from_hand").to_proto())


def add_to_server(server: grpc.Server, driver: RobotDriver) -> None:
    robot_pb2_grpc.add_RobotServiceServicer_to_server(RobotServicer(driver), server)
