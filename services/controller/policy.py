"""The diffusion policy as a plain Python API: raw observations in, un-normalised action chunks out.

`predict` does all preprocessing (resize to the encoders' input, mask resize, state normalisation), computes
the image features (in-process encoders, or a `FeaturesAPI` such as the features service's client), then runs
the DDIM loop with the condition's cross-attention K/V computed once per chunk. One thread at a time: the
serving layer owns threading and batching.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from dexgrasp_client.errors import InvalidArgument
from dexgrasp_client.features import FeaturesAPI
from services.features.encoders import Encoder, EncoderSpec, build_encoder, encoder_spec, resize_square, to_pixels
from sim_robot.dataset import CAMERAS, DEFAULT_RESOLUTION, ROBOT

from . import checkpoint as ckpt
from .diffusion import initial_noise, make_scheduler, sample
from .model import ControllerModel
from .normalizer import Normalizer
from .presets import ControllerConfig


@dataclass
class PolicyInfo:
    model_id: str
    preset: str
    horizon: int
    action_dim: int
    state_dim: int
    execute_steps: int
    inference_steps: int
    control_hz: float
    image_sizes: dict[str, tuple[int, int]]  # camera -> (width, height) the model expects as input
    mask_size: tuple[int, int]  # (width, height): the head image's
    joint_names: list[str]
    noise_scale: float


@dataclass
class PolicyBatch:
    head: np.ndarray  # [B, H, W, 3] uint8 RGB
    wrist: np.ndarray  # [B, H, W, 3] uint8 RGB
    state: np.ndarray  # [B, state_dim] float, robot units
    mask: np.ndarray  # [B, H, W] bool, head-image pixels
    seeds: list[int | None]  # per sample; None: nondeterministic


def mask_pixels(mask: np.ndarray | torch.Tensor, size: int) -> torch.Tensor:
    """bool [B, H, W] → float [B, 1, size, size] in 0..1 (area-averaged, so thin objects do not vanish)."""
    m = torch.as_tensor(np.asarray(mask, dtype=np.float32) if isinstance(mask, np.ndarray) else mask.float())
    return resize_square(m[:, None], size)


class DiffusionPolicy:
    def __init__(self, model: ControllerModel, normalizer: Normalizer, *, camera_sizes: dict[str, tuple[int, int]],
                 joint_names: list[str], model_id: str, features: FeaturesAPI | None = None,
                 device: str | torch.device = "cpu") -> None:
        self.model = model.to(device).eval()
        self.config: ControllerConfig = model.config
        self.normalizer = normalizer
        self.camera_sizes = {k: (int(v[0]), int(v[1])) for k, v in camera_sizes.items()}
        if sorted(self.camera_sizes) != sorted(CAMERAS):
            raise InvalidArgument(f"camera_sizes must name {list(CAMERAS)}, got {sorted(self.camera_sizes)}")
        self.joint_names = list(joint_names)
        self.model_id = model_id
        self.device = torch.device(device)
        self.features = features
        self.scheduler = make_scheduler(self.config)
        self._frozen: dict[str, Encoder] = {}
        if features is None:
            # One module per distinct frozen encoder (the CPU preset uses the same one for both cameras).
            for camera, spec in (("head", model.head_spec), ("wrist", model.wrist_spec)):
                if not spec.trainable:
                    same = next((e for e in self._frozen.values() if e.spec == spec), None)
                    self._frozen[camera] = same or build_encoder(spec.encoder_id, input_size=spec.input_size,
                                                                 device=self.device)

    # ------------------------------------------------------------------------------------------ building
    @classmethod
    def from_config(cls, config: ControllerConfig, normalizer: Normalizer | None = None, *,
                    camera_sizes: dict[str, tuple[int, int]] | None = None, features: FeaturesAPI | None = None,
                    device: str | torch.device = "cpu", seed: int = 0) -> "DiffusionPolicy":
        """A randomly initialised policy (tests, benchmarks)."""
        torch.manual_seed(seed)
        model = build_model(config)
        return cls(model, normalizer or Normalizer.identity(config.action_dim, config.state_dim, config.action_frame),
                   camera_sizes=camera_sizes or {c: DEFAULT_RESOLUTION for c in CAMERAS},
                   joint_names=list(ROBOT.joint_names), model_id=f"{config.preset}-random-init-seed{seed}",
                   features=features, device=device)

    @classmethod
    def from_checkpoint(cls, path: str | Path, device: str | torch.device = "cpu", *,
                        features: FeaturesAPI | None = None) -> "DiffusionPolicy":
        meta = ckpt.read_meta(path)
        model = build_model(meta.config, meta.encoder_input_size)
        ckpt.load_state(model, ckpt.read_weights(path, "cpu"), str(path))
        return cls(model, meta.normalizer, camera_sizes=meta.camera_sizes, joint_names=meta.joint_names,
                   model_id=meta.model_id, features=features, device=device)

    def save(self, path: str | Path, *, dataset: dict | None = None, training: dict | None = None) -> Path:
        """This policy's trainable weights and everything needed to rebuild it, as a checkpoint directory."""
        meta = ckpt.CheckpointMeta(config=self.config, normalizer=self.normalizer, camera_sizes=self.camera_sizes,
                                   joint_names=self.joint_names, model_id=self.model_id, dataset=dataset or {},
                                   training=training or {}, encoder_input_size=self.model.head_spec.input_size)
        return ckpt.save(path, self.model.state_dict(), meta)

    # ------------------------------------------------------------------------------------------ describing
    def info(self) -> PolicyInfo:
        c = self.config
        return PolicyInfo(model_id=self.model_id, preset=c.preset, horizon=c.horizon, action_dim=c.action_dim,
                          state_dim=c.state_dim, execute_steps=c.execute_steps, inference_steps=c.inference_steps,
                          control_hz=c.control_hz, image_sizes=dict(self.camera_sizes),
                          mask_size=self.camera_sizes["head"], joint_names=list(self.joint_names),
                          noise_scale=c.noise_scale)

    def validate(self, head: np.ndarray, wrist: np.ndarray, state: np.ndarray, mask: np.ndarray) -> None:
        """Checks one observation ([H, W, 3] ...) or a batch ([B, H, W, 3] ...); raises InvalidArgument."""
        batched = isinstance(head, np.ndarray) and head.ndim == 4
        lead = 1 if batched else 0
        for name, image in (("head", head), ("wrist", wrist)):
            if not isinstance(image, np.ndarray):
                raise InvalidArgument(f"{name}: expected a numpy array, got {type(image).__name__}")
            if image.dtype != np.uint8:
                raise InvalidArgument(f"{name}: expected dtype uint8 (RGB), got {image.dtype}")
            w, h = self.camera_sizes[name]
            if image.shape[lead:] != (h, w, 3):
                raise InvalidArgument(f"{name}: expected {w}×{h} RGB ({'[B, ' if batched else '['}{h}, {w}, 3]), "
                                      f"got shape {list(image.shape)}")
        state = np.asarray(state)
        if state.dtype.kind not in "fiu":
            raise InvalidArgument(f"state: expected numbers, got dtype {state.dtype}")
        if state.shape[lead:] != (self.config.state_dim,):
            raise InvalidArgument(f"state: expected {self.config.state_dim} values "
                                  f"({', '.join(self.joint_names)}), got shape {list(state.shape)}")
        if not np.isfinite(state).all():
            raise InvalidArgument("state: contains NaN or Inf")
        if not isinstance(mask, np.ndarray) or mask.dtype.kind not in "bui":
            raise InvalidArgument(f"mask: expected a bool array, got {getattr(mask, 'dtype', type(mask).__name__)}")
        w, h = self.camera_sizes["head"]
        if mask.shape[lead:] != (h, w):
            raise InvalidArgument(f"mask: expected the head image's size {w}×{h} ([{'B, ' if batched else ''}{h}, {w}]),"
                                  f" got shape {list(mask.shape)}")
        if batched:
            sizes = {head.shape[0], wrist.shape[0], state.shape[0], mask.shape[0]}
            if len(sizes) != 1:
                raise InvalidArgument(f"batch sizes differ: head {head.shape[0]}, wrist {wrist.shape[0]}, "
                                      f"state {state.shape[0]}, mask {mask.shape[0]}")

    # ------------------------------------------------------------------------------------------ predicting
    def _tokens(self, camera: str, pixels: torch.Tensor, images: np.ndarray) -> torch.Tensor:
        trainable = self.model.head_encoder if camera == "head" else self.model.wrist_encoder
        if trainable is not None:
            return trainable(pixels)
        if self.features is not None:
            tokens, _ = self.features.encode(camera, images)
            return torch.as_tensor(np.asarray(tokens, dtype=np.float32), device=self.device)
        return self._frozen[camera](pixels)

    @torch.inference_mode()
    def predict(self, batch: PolicyBatch) -> tuple[np.ndarray, dict[str, float]]:
        """→ actions [B, horizon, action_dim] float32 joint targets, timing {preprocess, features, inference} ms."""
        self.validate(batch.head, batch.wrist, batch.state, batch.mask)
        if batch.head.ndim != 4:
            raise InvalidArgument("predict: PolicyBatch arrays need a leading batch axis")
        t0 = time.perf_counter()
        size = self.model.head_spec.input_size
        remote = self.features is not None
        head_px = None if remote else to_pixels(batch.head, size).to(self.device)
        wrist_px = None if remote else to_pixels(batch.wrist, size).to(self.device)
        mask = mask_pixels(batch.mask, size).to(self.device)
        raw_state = torch.as_tensor(np.asarray(batch.state, dtype=np.float32), device=self.device)
        state = self.normalizer.state.normalise(raw_state)
        t1 = time.perf_counter()
        head_tokens = self._tokens("head", head_px, batch.head)
        wrist_tokens = self._tokens("wrist", wrist_px, batch.wrist)
        t2 = time.perf_counter()
        observation = self.model.observation(head_tokens, wrist_tokens, mask, state)
        c = self.config
        noise = c.noise_scale * initial_noise(batch.head.shape[0], c.horizon, c.action_dim, batch.seeds, self.device)
        chunk = sample(self.model.dit, observation, self.scheduler, noise, c.inference_steps)
        actions = self.normalizer.decode_actions(chunk.float(), raw_state).cpu().numpy().astype(np.float32)
        t3 = time.perf_counter()
        return actions, {"preprocess": 1e3 * (t1 - t0), "features": 1e3 * (t2 - t1), "inference": 1e3 * (t3 - t2)}


def encoder_specs(config: ControllerConfig, input_size: int | None = None) -> tuple[EncoderSpec, EncoderSpec]:
    size = input_size or config.image_size
    return encoder_spec(config.head_encoder, size), encoder_spec(config.wrist_encoder, size)


def build_model(config: ControllerConfig, input_size: int | None = None) -> ControllerModel:
    head, wrist = encoder_specs(config, input_size)
    if head.input_size != config.image_size and input_size is None:
        raise InvalidArgument(f"preset {config.preset!r}: image_size {config.image_size} but encoder "
                              f"{config.head_encoder} takes {head.input_size} px")
    return ControllerModel(config, head, wrist)
