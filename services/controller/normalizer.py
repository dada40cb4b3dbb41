"""Action and state normalisation to [-1, 1], fitted on a dataset and stored in the checkpoint.

Per dimension min-max: DDIM's `clip_sample` clips the denoised chunk to [-1, 1], so the training data must
fill exactly that range. A dimension that never moves in the data (e.g. a joint the expert never uses) gets
a unit range around its value, so it maps to 0 instead of dividing by zero.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from dexgrasp_client.errors import InvalidArgument

MIN_RANGE = 1e-4  # [rad] below this a dimension counts as constant


@dataclass(frozen=True)
class Range:
    low: np.ndarray  # [D] float64
    high: np.ndarray

    @classmethod
    def fit(cls, values: np.ndarray, what: str) -> "Range":
        values = np.asarray(values, dtype=np.float64)
        if values.ndim != 2 or values.shape[0] == 0:
            raise InvalidArgument(f"{what}: need [N, D] values to fit a normaliser, got shape {values.shape}")
        if not np.isfinite(values).all():
            raise InvalidArgument(f"{what}: data contain NaN or Inf")
        low, high = values.min(0), values.max(0)
        flat = (high - low) < MIN_RANGE
        centre = (high + low) / 2
        return cls(np.where(flat, centre - 0.5, low), np.where(flat, centre + 0.5, high))

    def normalise(self, x: torch.Tensor) -> torch.Tensor:
        low, high = (torch.as_tensor(a, dtype=x.dtype, device=x.device) for a in (self.low, self.high))
        return (x - low) / (high - low) * 2.0 - 1.0

    def denormalise(self, x: torch.Tensor) -> torch.Tensor:
        low, high = (torch.as_tensor(a, dtype=x.dtype, device=x.device) for a in (self.low, self.high))
        return (x + 1.0) / 2.0 * (high - low) + low

    def to_json(self) -> dict[str, list[float]]:
        return {"low": self.low.tolist(), "high": self.high.tolist()}

    @classmethod
    def from_json(cls, data: dict[str, Any], what: str, dim: int) -> "Range":
        low, high = np.asarray(data["low"], dtype=np.float64), np.asarray(data["high"], dtype=np.float64)
        if low.shape != (dim,) or high.shape != (dim,):
            raise InvalidArgument(f"normaliser {what}: expected {dim} values, got low {low.shape}, high {high.shape}")
        if not (high > low).all():
            raise InvalidArgument(f"normaliser {what}: high must exceed low in every dimension")
        return cls(low, high)


@dataclass(frozen=True)
class Normalizer:
    action: Range
    state: Range

    @classmethod
    def fit(cls, actions: np.ndarray, states: np.ndarray) -> "Normalizer":
        return cls(Range.fit(actions, "action"), Range.fit(states, "state"))

    @classmethod
    def identity(cls, action_dim: int, state_dim: int) -> "Normalizer":
        """Maps [-1, 1] to itself: for randomly initialised models in tests."""
        return cls(Range(-np.ones(action_dim), np.ones(action_dim)), Range(-np.ones(state_dim), np.ones(state_dim)))

    def to_json(self) -> dict[str, Any]:
        return {"kind": "minmax[-1,1]", "action": self.action.to_json(), "state": self.state.to_json()}

    @classmethod
    def from_json(cls, data: dict[str, Any], action_dim: int, state_dim: int) -> "Normalizer":
        if data.get("kind") != "minmax[-1,1]":
            raise InvalidArgument(f"normaliser kind {data.get('kind')!r} is not supported (expected 'minmax[-1,1]')")
        return cls(Range.from_json(data["action"], "action", action_dim),
                   Range.from_json(data["state"], "state", state_dim))
