"""Action and state normalisation to [-1, 1], fitted on a dataset and stored in the checkpoint.

Per dimension min-max: DDIM's `clip_sample` clips the denoised chunk to [-1, 1], so the training data must
fill exactly that range. A dimension that never moves in the data (e.g. a joint the expert never uses) gets
a unit range around its value, so it maps to 0 instead of dividing by zero.

Action frames: `absolute` chunks are joint targets as the paper's are; `state-relative` chunks are targets
minus the state the chunk starts from. The relative frame makes "stay where you are" the zero chunk, so the
network need not learn to copy the state into all H actions before it can learn where to move — on small
datasets that copy is what it fails at first (the chunk then jumps at every re-plan).

Relative chunks get one range per (chunk step, joint): a motion 30 steps ahead spans far more than the next
step's, and with one range per joint the actions the robot executes next would fill a small part of [-1, 1]
— the loss would hardly weigh their errors (measured: docs/controller.md). Absolute targets keep one range per
joint, as the paper's.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from dexgrasp_client.errors import InvalidArgument

MIN_RANGE = 1e-4  # [rad] below this a dimension counts as constant
ACTION_FRAMES = ("absolute", "state-relative")


@dataclass(frozen=True)
class Range:
    low: np.ndarray  # [D] float64, or [H, D] for per-step ranges of chunks
    high: np.ndarray

    @classmethod
    def fit(cls, values: np.ndarray, what: str) -> "Range":
        """Ranges over axis 0 of [N, D] (or [N, H, D]) values."""
        values = np.asarray(values, dtype=np.float64)
        if values.ndim not in (2, 3) or values.shape[0] == 0:
            raise InvalidArgument(f"{what}: need [N, D] or [N, H, D] values to fit a normaliser, got shape "
                                  f"{values.shape}")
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
    def from_json(cls, data: dict[str, Any], what: str, dim: int, horizon: int | None = None) -> "Range":
        """`horizon`: also accept per-step ranges [horizon, dim]."""
        low, high = np.asarray(data["low"], dtype=np.float64), np.asarray(data["high"], dtype=np.float64)
        shapes = [(dim,)] + ([(horizon, dim)] if horizon else [])
        if low.shape not in shapes or high.shape != low.shape:
            raise InvalidArgument(f"normaliser {what}: expected shape {' or '.join(map(str, shapes))}, got low "
                                  f"{low.shape}, high {high.shape}")
        if not (high > low).all():
            raise InvalidArgument(f"normaliser {what}: high must exceed low in every dimension")
        return cls(low, high)


def to_frame(chunks, state, frame: str):
    """Chunks [B, H, A] in robot units → in `frame` (numpy or torch alike)."""
    return chunks - state[:, None] if frame == "state-relative" else chunks


def check_action_frame(frame: str) -> str:
    if frame not in ACTION_FRAMES:
        raise InvalidArgument(f"action frame {frame!r} is not supported; use one of {list(ACTION_FRAMES)}")
    return frame


@dataclass(frozen=True)
class Normalizer:
    action: Range  # of the chunk values in `action_frame`
    state: Range
    action_frame: str = "absolute"

    def __post_init__(self) -> None:
        check_action_frame(self.action_frame)

    @classmethod
    def fit(cls, chunks: list[np.ndarray], states: list[np.ndarray], action_frame: str = "absolute") -> "Normalizer":
        """Per episode: `chunks` [T, H, A] (the action chunk at each step) and `states` [T, S]."""
        check_action_frame(action_frame)
        if len(chunks) != len(states) or not chunks:
            raise InvalidArgument(f"normaliser: need chunks and states of the same episodes, got {len(chunks)} "
                                  f"and {len(states)}")
        extremes = []  # min and max per episode: the range of all values without holding them all at once
        for c, s in zip(chunks, states):
            c, s = np.asarray(c, dtype=np.float64), np.asarray(s, dtype=np.float64)
            if c.ndim != 3 or s.ndim != 2 or c.shape[0] != s.shape[0] or c.shape[2] != s.shape[1]:
                raise InvalidArgument(f"normaliser: need chunks [T, H, A] and states [T, A], got {c.shape} and "
                                      f"{s.shape}")
            values = to_frame(c, s, action_frame)
            if action_frame != "state-relative":
                values = values.reshape(-1, c.shape[2])
            if not np.isfinite(values).all():
                raise InvalidArgument("action: data contain NaN or Inf")
            extremes += [values.min(0), values.max(0)]
        return cls(Range.fit(np.stack(extremes), "action"), Range.fit(np.concatenate(states), "state"), action_frame)

    @classmethod
    def identity(cls, action_dim: int, state_dim: int, action_frame: str = "absolute") -> "Normalizer":
        """Maps [-1, 1] to itself: for randomly initialised models in tests."""
        return cls(Range(-np.ones(action_dim), np.ones(action_dim)), Range(-np.ones(state_dim), np.ones(state_dim)),
                   action_frame)

    def encode_actions(self, chunks: torch.Tensor, state: torch.Tensor) -> torch.Tensor:
        """Robot-unit chunks [B, H, A] starting from `state` [B, A] → the model's normalised chunks."""
        return self.action.normalise(to_frame(chunks, state, self.action_frame))

    def decode_actions(self, normalised: torch.Tensor, state: torch.Tensor) -> torch.Tensor:
        chunks = self.action.denormalise(normalised)
        return chunks + state[:, None] if self.action_frame == "state-relative" else chunks

    def to_json(self) -> dict[str, Any]:
        return {"kind": "minmax[-1,1]", "action_frame": self.action_frame, "action": self.action.to_json(),
                "state": self.state.to_json()}

    @classmethod
    def from_json(cls, data: dict[str, Any], action_dim: int, state_dim: int,
                  horizon: int | None = None) -> "Normalizer":
        if data.get("kind") != "minmax[-1,1]":
            raise InvalidArgument(f"normaliser kind {data.get('kind')!r} is not supported (expected 'minmax[-1,1]')")
        return cls(Range.from_json(data["action"], "action", action_dim, horizon),
                   Range.from_json(data["state"], "state", state_dim),
                   check_action_frame(str(data.get("action_frame", "absolute"))))
