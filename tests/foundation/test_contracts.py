"""The .proto contracts: generated code in sync, every part's service present, dependency directions kept."""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "protos"))

import generate  # noqa: E402  (protos/generate.py)


def test_generated_code_matches_the_proto_files():
    stale = generate.drift(generate.generate())
    assert not stale, f"run `python protos/generate.py`: stale {stale}"


def test_drift_is_detected():
    files = generate.generate()
    files["robot_pb2.py"] += "\n# edited by hand\n"
    assert generate.drift(files) == ["robot_pb2.py"]


@pytest.mark.parametrize("service, methods", [
    ("RobotService", {"Describe", "Observe", "StreamObservations", "ExecuteChunk", "Reset", "Place", "EStop",
                      "LoadScene", "AcquireControl", "ReleaseControl"}),
    ("PlannerService", {"Propose", "Ground", "Verify", "CheckCompletion"}),
    ("PerceptionService", {"Segment", "StartTracking", "StepTracking", "StopTracking"}),
    ("FeaturesService", {"Describe", "Encode"}),
    ("ControllerService", {"Describe", "Predict", "Control"}),
    ("OrchestratorService", {"SubmitTask", "GetTask", "ListTasks", "CancelTask", "StreamEvents"}),
])
def test_each_part_has_its_versioned_service(service, methods):
    import importlib

    module = importlib.import_module(f"dexgrasp_client.v1.{service.removesuffix('Service').lower()}_pb2")
    desc = module.DESCRIPTOR.services_by_name[service]
    assert desc.full_name == f"dexgrasp.v1.{service}"
    assert methods <= {m.name for m in desc.methods}


def test_controller_control_stream_is_bidirectional():
    from dexgrasp_client.v1 import controller_pb2

    method = controller_pb2.DESCRIPTOR.services_by_name["ControllerService"].methods_by_name["Control"]
    assert method.client_streaming and method.server_streaming


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


@pytest.mark.parametrize("folder, forbidden", [
    ("clients/dexgrasp_client", {"services", "sim_robot", "torch", "mujoco", "cv2", "fastapi"}),
    ("clients/dexgrasp_client/errors.py", {"grpc"}),
    ("sim_robot", {"services"}),
    ("services/common", set()),
])
def test_dependency_directions(folder, forbidden):
    offenders = {}
    paths = [ROOT / folder] if folder.endswith(".py") else (ROOT / folder).rglob("*.py")
    for path in paths:
        bad = _imports(path) & forbidden
        if folder == "services/common":
            text = path.read_text()
            bad = {m for m in ("services.robot", "services.planner", "services.perception", "services.features",
                               "services.controller", "services.orchestrator") if m in text}
        if bad:
            offenders[str(path.relative_to(ROOT))] = sorted(bad)
    assert not offenders


def test_service_cores_import_no_transport():
    """A service's core (everything but its adapters and assembly) imports no gRPC or FastAPI."""
    adapters = {"grpc_service.py", "http_api.py", "service.py", "settings.py", "__init__.py"}
    offenders = {}
    for path in (ROOT / "services").glob("*/*.py"):
        if path.parent.name in ("common", "cli") or path.name in adapters:
            continue
        bad = _imports(path) & {"grpc", "fastapi", "uvicorn"}
        if bad:
            offenders[str(path.relative_to(ROOT))] = sorted(bad)
    assert not offenders


def test_generator_check_mode_exits_zero_when_in_sync():
    assert subprocess.run([sys.executable, str(ROOT / "protos" / "generate.py"), "--check"]).returncode == 0
