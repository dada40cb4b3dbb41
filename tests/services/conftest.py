"""Shared fixtures of the controller and features tests: a tiny synthetic demonstration dataset."""

from __future__ import annotations

import numpy as np
import pytest

from sim_robot.dataset import DatasetWriter, EpisodeData

TINY_SIZE = (32, 24)  # (width, height) of the tiny dataset's frames


def write_tiny_dataset(path, episodes: int = 4, steps: int = 12, seed: int = 0, table_masks: bool = False,
                       grasps: tuple[str, ...] = ()) -> None:
    """Episodes whose actions follow the state smoothly and whose mask marks a moving square; with `table_masks`
    the bottom half of both cameras' views is a white table top; `grasps` gives episode e the manifest's grasp
    kind grasps[e % len(grasps)]."""
    rng = np.random.default_rng(seed)
    w, h = TINY_SIZE
    with DatasetWriter(path, camera_sizes={"head": TINY_SIZE, "wrist": TINY_SIZE}, collection={"test": seed}) as wr:
        for e in range(episodes):
            start = rng.uniform(-1, 1, 13)
            goal = rng.uniform(-1, 1, 13)
            alpha = np.linspace(0, 1, steps)[:, None]
            state = (1 - alpha) * start + alpha * goal
            action = np.vstack([state[1:], state[-1:]])
            head = rng.integers(0, 255, (steps, h, w, 3), dtype=np.uint8)
            wrist = rng.integers(0, 255, (steps, h, w, 3), dtype=np.uint8)
            mask = np.zeros((steps, h, w), bool)
            for t in range(steps):
                x = 4 + (t + e) % 16
                mask[t, 8:16, x:x + 8] = True
                head[t, 8:16, x:x + 8] = (200, 40, 40)
            tables = {}
            if table_masks:
                table = np.zeros((steps, h, w), bool)
                table[:, h // 2:] = True
                table &= ~mask
                head[table], wrist[table] = 237, 237
                tables = {"head_table": table, "wrist_table": table}
            wr.append(EpisodeData(head=head, wrist=wrist, state=state, action=action, mask=mask, scene={},
                                  scene_id=f"tiny-{e}", split="test", target="cube", **tables,
                                  extra={"grasp": grasps[e % len(grasps)]} if grasps else {}))


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory):
    path = tmp_path_factory.mktemp("tiny_dataset") / "data"
    write_tiny_dataset(path)
    return path


@pytest.fixture
def make_tiny_dataset(tmp_path):
    """Writes a tiny dataset under tmp_path/<name> with write_tiny_dataset's options; returns its path."""
    def make(name: str = "data", **options):
        write_tiny_dataset(tmp_path / name, **options)
        return tmp_path / name
    return make
