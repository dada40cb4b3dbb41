"""Controller checkpoints: a directory with `model.safetensors` and `config.json` — never a pickle.

config.json holds everything needed to rebuild and trust the model: the controller config (preset and every
hyper-parameter), the encoder specs, the normaliser, the camera sizes and joint order it was trained for, the
dataset fingerprint and the training step. Loading checks the weights against the model the config builds
and names every mismatching tensor. Training state for resume (optimizer, schedule, EMA) is stored beside it
in the same two formats (`train_state.safetensors` + `train_state.json`).
"""

from __future__ import annotations

import json
import os
import shutil
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
from safetensors.torch import load_file, save_file

from dexgrasp_client.errors import FailedPrecondition, InvalidArgument, NotFound

from .normalizer import Normalizer
from .presets import ControllerConfig

FORMAT = "dexgrasp-controller"
FORMAT_VERSION = 1
WEIGHTS_FILE = "model.safetensors"
CONFIG_FILE = "config.json"
TRAIN_STATE_FILE = "train_state.safetensors"
TRAIN_META_FILE = "train_state.json"


@dataclass
class CheckpointMeta:
    config: ControllerConfig
    normalizer: Normalizer
    camera_sizes: dict[str, tuple[int, int]]  # camera -> (width, height) of the frames the model takes
    joint_names: list[str]
    model_id: str
    dataset: dict[str, Any] = field(default_factory=dict)  # fingerprint, path, episodes
    training: dict[str, Any] = field(default_factory=dict)  # step, epoch, loss, weights ("ema"/"raw")
    encoder_input_size: int | None = None

    def to_json(self) -> dict[str, Any]:
        return {"format": FORMAT, "format_version": FORMAT_VERSION, "model_id": self.model_id,
                "preset": self.config.preset, "config": self.config.to_json(),
                "encoders": {"head": self.config.head_encoder, "wrist": self.config.wrist_encoder,
                             "input_size": self.encoder_input_size or self.config.image_size},
                "normalizer": self.normalizer.to_json(),
                "camera_sizes": {k: list(v) for k, v in self.camera_sizes.items()},
                "joint_names": list(self.joint_names), "dataset": self.dataset, "training": self.training}

    @classmethod
    def from_json(cls, data: dict[str, Any], where: str) -> "CheckpointMeta":
        if data.get("format") != FORMAT:
            raise InvalidArgument(f"{where}: format {data.get('format')!r}, expected {FORMAT!r}")
        if data.get("format_version") != FORMAT_VERSION:
            raise InvalidArgument(f"{where}: format version {data.get('format_version')!r}, this reader knows "
                                  f"{FORMAT_VERSION}")
        config = ControllerConfig.from_json(data["config"])
        normalizer = Normalizer.from_json(data["normalizer"], config.action_dim, config.state_dim, config.horizon)
        if normalizer.action_frame != config.action_frame:
            raise InvalidArgument(f"{where}: the normaliser's action frame {normalizer.action_frame!r} differs from "
                                  f"the config's {config.action_frame!r}")
        return cls(config=config, normalizer=normalizer,
                   camera_sizes={k: (int(v[0]), int(v[1])) for k, v in data["camera_sizes"].items()},
                   joint_names=list(data["joint_names"]), model_id=str(data["model_id"]),
                   dataset=dict(data.get("dataset", {})), training=dict(data.get("training", {})),
                   encoder_input_size=int(data.get("encoders", {}).get("input_size", config.image_size)))


def _atomic_dir(target: Path) -> Path:
    staging = target.with_name(f".{target.name}.{uuid.uuid4().hex[:8]}.tmp")
    staging.mkdir(parents=True)
    return staging


def _publish(staging: Path, target: Path) -> None:
    # Replace the previous checkpoint only once the new one is complete on disk.
    if target.exists():
        old = target.with_name(f".{target.name}.{uuid.uuid4().hex[:8]}.old")
        os.replace(target, old)
        os.replace(staging, target)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.replace(staging, target)


def save(path: str | Path, state: dict[str, torch.Tensor], meta: CheckpointMeta,
         train_tensors: dict[str, torch.Tensor] | None = None, train_meta: dict[str, Any] | None = None) -> Path:
    """Write a checkpoint directory atomically."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    staging = _atomic_dir(target)
    try:
        save_file({k: v.detach().contiguous().cpu() for k, v in state.items()}, str(staging / WEIGHTS_FILE),
                  metadata={"format": FORMAT, "model_id": meta.model_id})
        (staging / CONFIG_FILE).write_text(json.dumps(meta.to_json(), indent=1) + "\n")
        if train_tensors is not None:
            save_file({k: v.detach().contiguous().cpu() for k, v in train_tensors.items()},
                      str(staging / TRAIN_STATE_FILE))
            (staging / TRAIN_META_FILE).write_text(json.dumps(train_meta or {}, indent=1) + "\n")
        _publish(staging, target)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return target


def read_meta(path: str | Path) -> CheckpointMeta:
    path = Path(path)
    config_file = path / CONFIG_FILE
    if not config_file.is_file():
        raise NotFound(f"{path}: not a controller checkpoint (no {CONFIG_FILE}; expected a directory with "
                       f"{WEIGHTS_FILE} and {CONFIG_FILE})")
    try:
        data = json.loads(config_file.read_text())
    except json.JSONDecodeError as exc:
        raise InvalidArgument(f"{config_file}: not valid JSON ({exc})") from None
    return CheckpointMeta.from_json(data, str(config_file))


def read_weights(path: str | Path, device: str | torch.device = "cpu") -> dict[str, torch.Tensor]:
    file = Path(path) / WEIGHTS_FILE
    if not file.is_file():
        raise NotFound(f"{path}: no {WEIGHTS_FILE}")
    return load_file(str(file), device=str(device))


def load_state(module: torch.nn.Module, state: dict[str, torch.Tensor], where: str) -> None:
    """Load weights strictly; a mismatch names each missing, unexpected and differently shaped tensor."""
    own = module.state_dict()
    missing = sorted(set(own) - set(state))
    unexpected = sorted(set(state) - set(own))
    shapes = [f"{k}: checkpoint {list(state[k].shape)} vs model {list(own[k].shape)}"
              for k in sorted(set(own) & set(state)) if state[k].shape != own[k].shape]
    if missing or unexpected or shapes:
        parts = []
        if shapes:
            parts.append(f"{len(shapes)} shape mismatches ({'; '.join(shapes[:5])})")
        if missing:
            parts.append(f"{len(missing)} tensors missing from the checkpoint ({', '.join(missing[:5])})")
        if unexpected:
            parts.append(f"{len(unexpected)} unexpected tensors ({', '.join(unexpected[:5])})")
        raise FailedPrecondition(f"{where}: weights do not match the model its config builds: "
                                 + "; ".join(parts))
    module.load_state_dict(state, strict=True)


def config_differences(a: ControllerConfig, b: ControllerConfig, *, ignore: tuple[str, ...] = ()) -> list[str]:
    da, db = a.to_json(), b.to_json()
    return [f"{k}: {da[k]!r} vs {db[k]!r}" for k in da if da[k] != db[k] and k not in ignore]


def read_train_state(path: str | Path) -> tuple[dict[str, torch.Tensor], dict[str, Any]] | None:
    path = Path(path)
    if not (path / TRAIN_STATE_FILE).is_file():
        return None
    return load_file(str(path / TRAIN_STATE_FILE)), json.loads((path / TRAIN_META_FILE).read_text())


# ------------------------------------------------------------------------- optimizer state without pickle
def flatten_optimizer(state: dict[str, Any]) -> tuple[dict[str, torch.Tensor], dict[str, Any]]:
    """torch optimizer state_dict → (tensors, JSON): tensors keyed "state.<param>.<name>"."""
    tensors: dict[str, torch.Tensor] = {}
    scalars: dict[str, dict[str, Any]] = {}
    for pid, entry in state["state"].items():
        for name, value in entry.items():
            if torch.is_tensor(value):
                tensors[f"state.{pid}.{name}"] = value
            else:
                scalars.setdefault(str(pid), {})[name] = value
    return tensors, {"param_groups": state["param_groups"], "scalars": scalars}


def unflatten_optimizer(tensors: dict[str, torch.Tensor], meta: dict[str, Any]) -> dict[str, Any]:
    state: dict[int, dict[str, Any]] = {}
    for key, value in tensors.items():
        if key.startswith("state."):
            _, pid, name = key.split(".", 2)
            state.setdefault(int(pid), {})[name] = value
    for pid, entry in meta.get("scalars", {}).items():
        state.setdefault(int(pid), {}).update(entry)
    return {"state": state, "param_groups": meta["param_groups"]}
