"""Hyper-parameter presets of the diffusion controller, defined once (paper Appendix A, Table "Hyper-parameters").

`paper` is the paper's model (DINOv2 B/14 head + L/14 wrist at 518 px, DiT 1024×12, 163M trainable parameters,
ε-prediction of absolute joint targets, H = 64, for GPUs). `cpu` is the offline default, sized to denoise a chunk
inside the real-time budget on a 2-core CPU and to learn from the few demonstrations and epochs this CPU affords:
H = 32 (half the DiT cost; 6 of 32 are executed), chunks relative to the current state, and v-prediction —
measured on the emulator's demonstrations, the paper's ε-prediction left DDIM's early steps ignoring the
observation (docs/controller.md). `cpu-trainable` swaps its fixed encoders for small trainable ones (the paper's
encoder ablation).
"""

from __future__ import annotations

import dataclasses
import difflib
from dataclasses import dataclass
from typing import Any

from dexgrasp_client.errors import InvalidArgument
from services.features.encoders import CONV_SMALL, PATCH_DESCRIPTORS

from .normalizer import check_action_frame

# What the DiT's output is trained to be (diffusers' names): the paper predicts the noise.
PREDICTION_TYPES = ("epsilon", "v_prediction")
ROBOT_DOF = 13  # the paper's state/action layout: 7 arm joints then 6 hand joints (sim_robot.spec)


def _starts_noisy(train_steps: int, steps: int) -> bool:
    """Whether DDIM's leading spacing leaves at most two strides of the noise schedule above its first step."""
    stride = train_steps // steps
    return train_steps - 1 - stride * (steps - 1) <= 2 * stride


# Fields that change only how a trained model is sampled and executed, not its weights or its training target:
# a checkpoint may be fine-tuned or resumed under other values (one trained before `noise_scale` existed reads 1).
INFERENCE_FIELDS = ("inference_steps", "noise_scale", "execute_steps")
# Inputs a fine-tune may add to a checkpoint trained without them: their layers start at zero, so the weights
# compute what they computed until the new input is learnt.
ADDABLE_FIELDS = ("mask_geometry",)


@dataclass(frozen=True)
class ControllerConfig:
    preset: str
    hidden: int  # common width of condition and action tokens
    layers: int  # DiT blocks
    heads: int
    mlp_ratio: float  # DiT MLP width / hidden (the paper's code: 1)
    head_encoder: str  # encoder ids (services.features.encoders)
    wrist_encoder: str
    image_size: int  # encoders' square input side [px]; the mask is resized to it too
    mask_vit_layers: int  # the randomly initialised mask ViT
    mask_vit_heads: int
    horizon: int = 64  # H: actions per chunk
    action_dim: int = ROBOT_DOF
    state_dim: int = ROBOT_DOF
    attn_dropout: float = 0.1
    # One extra condition token: an MLP of all observation tokens flattened (position-exact, one hop from every
    # action token). Not in the paper; the CPU presets use it because it made the small DiT learn several times
    # faster from few demonstrations (docs/controller.md).
    summary_token: bool = False
    # Where the target mask lies, as numbers (services.controller.model.mask_geometry: its centroid, spread and
    # box on the head image), added to the state and summary tokens. Not in the paper, and off: fine-tuned into
    # the shipped `cpu` weights it lifted 56 of 100 single-unseen objects against their 72 — the misses are the
    # grasp's height and side grasps, not the object's place (docs/controller.md).
    mask_geometry: bool = False
    # diffusers DDIMScheduler, the paper's table
    train_steps: int = 50
    # 16 is the paper's. More steps track DDIM's reverse path more finely: the shipped `cpu` checkpoint lifted 72
    # of 100 single-unseen objects at the first attempt with 25 against 64 with 16 (70 with 50), for ~20 ms
    # more per chunk on this CPU, so the `cpu` preset samples with 25 (docs/controller.md).
    inference_steps: int = 16
    # Scale of DDIM's starting noise: 1 samples the learnt distribution (the paper); below 1 the chunk is drawn
    # nearer its mode. Inference only, and a property of the weights: on the shipped `cpu` checkpoint 0.5 lifted
    # 64 of 100 single-unseen objects at the first attempt against 47 at 1; the `cpu-trainable` run lost at 0.5
    # (9 against 18), so it keeps 1 (docs/controller.md).
    noise_scale: float = 1.0
    beta_start: float = 1e-4
    beta_end: float = 0.02
    beta_schedule: str = "squaredcos_cap_v2"
    clip_sample: bool = True
    set_alpha_to_one: bool = True
    steps_offset: int = 0
    prediction_type: str = "epsilon"
    action_frame: str = "absolute"  # or "state-relative": see services.controller.normalizer
    # receding horizon
    execute_steps: int = 6
    control_hz: float = 20.0

    def __post_init__(self) -> None:
        if self.hidden % self.heads:
            raise InvalidArgument(f"hidden {self.hidden} must be divisible by heads {self.heads}")
        if not 0 < self.execute_steps <= self.horizon:
            raise InvalidArgument(f"execute_steps {self.execute_steps} must be in 1..horizon ({self.horizon})")
        if not 0 < self.inference_steps <= self.train_steps:
            raise InvalidArgument(f"inference_steps {self.inference_steps} must be in 1..train_steps "
                                  f"({self.train_steps})")
        # DDIM's "leading" spacing (the paper's) steps by train_steps // inference_steps from 0, so a count that
        # does not divide well starts sampling from far less noise than the chunk starts with: 32 of 50 starts
        # at timestep 31 and lifted nothing (0 of 100), where 16 starts at 45.
        if not _starts_noisy(self.train_steps, self.inference_steps):
            first = (self.train_steps // self.inference_steps) * (self.inference_steps - 1)
            fits = [n for n in range(1, self.train_steps + 1) if _starts_noisy(self.train_steps, n)]
            raise InvalidArgument(f"inference_steps {self.inference_steps}: DDIM would start at timestep {first} of "
                                  f"{self.train_steps - 1}, from too little noise; use one of {fits}")
        if not 0.0 <= self.noise_scale <= 1.0:
            raise InvalidArgument(f"noise_scale {self.noise_scale} must be in 0..1 (1: the learnt distribution)")
        check_action_frame(self.action_frame)
        if self.prediction_type not in PREDICTION_TYPES:
            raise InvalidArgument(f"prediction_type {self.prediction_type!r}: use one of {list(PREDICTION_TYPES)} "
                                  "('epsilon' is the paper's)")

    def to_json(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> "ControllerConfig":
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise InvalidArgument(f"controller config: unknown fields {unknown}; known: {sorted(names)}")
        return cls(**data)

    def replace(self, **changes: Any) -> "ControllerConfig":
        return dataclasses.replace(self, **changes)


_CPU_LEARNING = dict(horizon=32, action_frame="state-relative", prediction_type="v_prediction", attn_dropout=0.0,
                     summary_token=True)

PRESETS: dict[str, ControllerConfig] = {
    c.preset: c
    for c in (
        ControllerConfig(preset="paper", hidden=1024, layers=12, heads=8, mlp_ratio=1.0,
                         head_encoder="dinov2-vitb14", wrist_encoder="dinov2-vitl14", image_size=518,
                         mask_vit_layers=4, mask_vit_heads=12),
        ControllerConfig(preset="cpu", hidden=128, layers=4, heads=4, mlp_ratio=2.0,
                         head_encoder=PATCH_DESCRIPTORS, wrist_encoder=PATCH_DESCRIPTORS, image_size=112,
                         mask_vit_layers=2, mask_vit_heads=4, noise_scale=0.5, inference_steps=25, **_CPU_LEARNING),
        ControllerConfig(preset="cpu-trainable", hidden=128, layers=4, heads=4, mlp_ratio=2.0,
                         head_encoder=CONV_SMALL, wrist_encoder=CONV_SMALL, image_size=112,
                         mask_vit_layers=2, mask_vit_heads=4, **_CPU_LEARNING),
    )
}


def preset(name: str, **overrides: Any) -> ControllerConfig:
    if name not in PRESETS:
        near = difflib.get_close_matches(name, PRESETS, n=1)
        hint = f" (did you mean {near[0]!r}?)" if near else ""
        raise InvalidArgument(f"unknown controller preset {name!r}{hint}; available: {sorted(PRESETS)}")
    return PRESETS[name].replace(**overrides) if overrides else PRESETS[name]
