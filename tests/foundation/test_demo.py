"""The README's main job (`dexgrasp demo`) runs end to end over gRPC and writes its video and summary."""

import json
import os
import subprocess
import sys
from pathlib import Path

import cv2
import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.timeout(300)
def test_demo_grasps_over_grpc_and_writes_video_and_summary(tmp_path, free_port):
    env = {**os.environ, "MUJOCO_GL": "egl", "DEXGRASP_ROBOT_GRPC_PORT": str(free_port()),
           "DEXGRASP_ROBOT_HTTP_PORT": str(free_port())}
    proc = subprocess.run([sys.executable, "-m", "services.cli.main", "demo", "--out", str(tmp_path)], cwd=ROOT,
                          env=env, capture_output=True, text=True, timeout=280)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert proc.returncode == (0 if summary["grasped"] else 1), proc.stdout + proc.stderr
    assert summary["grasped"], "the demo's scripted grasp of scene 0 should succeed"
    assert summary["height_above_table_m"] >= 0.10 and 60 <= summary["steps"] <= 120
    video = cv2.VideoCapture(str(tmp_path / "head.mp4"))
    frames = int(video.get(cv2.CAP_PROP_FRAME_COUNT))
    assert frames >= summary["steps"] // 6 and int(video.get(cv2.CAP_PROP_FRAME_WIDTH)) == 640

