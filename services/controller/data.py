"""Training samples from demonstration datasets (sim_robot.dataset format, read lazily).

A sample is one step t of one episode: the head and wrist frames, the target mask and the state at t, and the
chunk of the next H actions a[t:t+H]; past the episode's end the last action repeats (the robot holds its final
target). Episodes, not steps, are split into training and validation, so validation measures unseen episodes.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dexgrasp_client.errors import InvalidArgument
from sim_robot.dataset import Dataset, DatasetError, DatasetUnion

from .normalizer import Normalizer


def open_dataset(path: str | Path | Sequence[str | Path], limit: int | None = None) -> Dataset:
    """One dataset directory, or several read as one (`DatasetUnion`)."""
    try:
        if isinstance(path, (str, Path)):
            return Dataset(path, limit)
        return Dataset(path[0], limit) if len(path) == 1 else DatasetUnion(path, limit)
    except DatasetError as exc:
        raise InvalidArgument(str(exc)) from None


def fingerprint(dataset: Dataset) -> str:
    """Identifies a dataset's content by its manifest (episode keys, lengths, recipe): 16 hex digits."""
    data = {"collection": dataset.collection, "camera_sizes": dataset.manifest["camera_sizes"],
            "episodes": [(e.key, e.steps, e.scene_id, e.target) for e in dataset.episodes]}
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]


def recipe_fingerprint(dataset: Dataset) -> str:
    """Identifies how a dataset is made (collection settings, camera sizes), whatever its length."""
    data = {"collection": dataset.collection, "camera_sizes": dataset.manifest["camera_sizes"],
            "path": str(Path(dataset.path).resolve())}
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]


def split_episodes(count: int, val_fraction: float, seed: int, min_val: int = 1) -> tuple[list[int], list[int]]:
    """Deterministic (train, val) episode indices; no validation when there are fewer than 2 episodes."""
    if count == 0:
        raise InvalidArgument("the dataset has no episodes")
    n_val = 0 if count < 2 or val_fraction <= 0 else max(min_val, int(round(count * val_fraction)))
    order = np.random.default_rng(seed).permutation(count)
    val = sorted(int(i) for i in order[:n_val])
    return sorted(int(i) for i in order[n_val:]), val


def action_windows(actions: np.ndarray, horizon: int) -> np.ndarray:
    """[T, A] → [T, horizon, A]: window t holds a[t : t+horizon], padded with the last action."""
    t = actions.shape[0]
    idx = np.minimum(np.arange(t)[:, None] + np.arange(horizon)[None], t - 1)
    return actions[idx]


def grasp_balance(dataset: Dataset, episodes: list[int]) -> np.ndarray:
    """Per-episode sampling weight under which every grasp kind (the manifest's `grasp`: top, side) gives the
    same share of the training samples, whatever its share of the episodes (unseen objects need the side grasp
    more often than the seen ones show it; measured, it bought nothing: docs/controller.md). Weight of one step of
    episode e: 1 / (kinds · steps of e's kind)."""
    kinds = []
    for i in episodes:
        info = dataset.episodes[i]
        kind = info.extra.get("grasp")
        if not kind:
            raise InvalidArgument(f"balancing by grasp kind needs each episode's `grasp` in the manifest "
                                  f"(recorded by `dexgrasp collect`); episode {info.key} has none")
        kinds.append(str(kind))
    steps = np.array([dataset.episodes[i].steps for i in episodes], dtype=np.float64)
    kind = np.array(kinds)
    per_kind = {k: steps[kind == k].sum() for k in set(kinds)}
    return np.array([1.0 / (len(per_kind) * per_kind[k]) for k in kinds])


@dataclass
class LowDim:
    """State and action of a set of episodes, in memory (they are small): per episode [T, 13]."""

    episodes: list[int]
    states: list[np.ndarray]
    actions: list[np.ndarray]

    @classmethod
    def load(cls, dataset: Dataset, episodes: list[int]) -> "LowDim":
        states, actions = [], []
        for i in episodes:
            ep = dataset.episode(i)
            states.append(np.asarray(ep.state[...], dtype=np.float32))
            actions.append(np.asarray(ep.action[...], dtype=np.float32))
        return cls(list(episodes), states, actions)

    def fit_normalizer(self, horizon: int, action_frame: str) -> Normalizer:
        return Normalizer.fit([action_windows(a, horizon) for a in self.actions], self.states, action_frame)

    def index(self) -> np.ndarray:
        """(N, 2) int64 of (position in `episodes`, t) for every step."""
        return np.concatenate([np.stack([np.full(len(s), k), np.arange(len(s))], 1)
                               for k, s in enumerate(self.states)]).astype(np.int64)
