"""The README's main job (`dexgrasp demo`): the whole stack as processes, a prompt in over HTTP, the grasp
done by the shipped controller on the planner's box and the tracker's mask, checked against the emulator."""

import json
import os
import subprocess
import sys
from pathlib import Path

import cv2
import pytest

ROOT = Path(__file__).resolve().parents[2]
STACK = ("robot", "planner", "perception", "controller", "orchestrator")


@pytest.mark.timeout(600)
def test_demo_runs_the_whole_stack_and_grasps_the_prompted_object(tmp_path, free_port):
    env = {**os.environ, "MUJOCO_GL": "egl"}
    for name in STACK:
        env[f"DEXGRASP_{name.upper()}_GRPC_PORT"] = str(free_port())
        env[f"DEXGRASP_{name.upper()}_HTTP_PORT"] = str(free_port())
    proc = subprocess.run([sys.executable, "-m", "services.cli.main", "demo", "--out", str(tmp_path)], cwd=ROOT,
                          env=env, capture_output=True, text=True, timeout=580)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["prompt"] == "grasp the red cup" and summary["task"]["status"] == "succeeded"
    # Not the planner's word alone: the emulator saw the target carried out of the workspace.
    assert summary["target_removed"], summary
    events = [json.loads(line) for line in (tmp_path / "events.jsonl").read_text().splitlines()]
    kinds = [e["kind"] for e in events]
    for earlier, later in (("proposal", "grounding"), ("grounding", "segmentation"), ("segmentation", "attempt"),
                           ("verification", "place")):
        assert kinds.index(earlier) < kinds.index(later), kinds
    last = [e for e in events if e["kind"] == "attempt"][-1]
    assert last["payload"]["grasped"] and not last["payload"]["carried_other"], last
    assert events[-1]["status"] == "succeeded"
    video = cv2.VideoCapture(str(tmp_path / "head.mp4"))
    assert int(video.get(cv2.CAP_PROP_FRAME_COUNT)) >= 5 and int(video.get(cv2.CAP_PROP_FRAME_WIDTH)) == 640
