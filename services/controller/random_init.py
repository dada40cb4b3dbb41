"""A randomly initialised controller checkpoint, written through the real checkpoint format.

For tests, benchmarks and smoke-testing a deployment before a model is trained: serving, batching, transport
and timing behave as with trained weights; the actions mean nothing.
"""

from __future__ import annotations

from pathlib import Path

from . import checkpoint as ckpt
from .policy import DiffusionPolicy
from .presets import preset

# The smallest model the architecture allows, for tests: one DiT block of width 32, a 16-action horizon.
TINY_OVERRIDES = dict(hidden=32, layers=1, heads=2, mlp_ratio=1.0, mask_vit_layers=1, mask_vit_heads=2,
                      horizon=16)


def random_policy(preset_name: str = "cpu", *, camera_sizes: dict[str, tuple[int, int]] | None = None,
                  seed: int = 0, **overrides) -> DiffusionPolicy:
    return DiffusionPolicy.from_config(preset(preset_name, **overrides), camera_sizes=camera_sizes, seed=seed)


def save_random_checkpoint(path: str | Path, preset_name: str = "cpu", *,
                           camera_sizes: dict[str, tuple[int, int]] | None = None, seed: int = 0,
                           **overrides) -> Path:
    """Writes a random-weight checkpoint of `preset_name` (with config `overrides`) to `path`."""
    policy = random_policy(preset_name, camera_sizes=camera_sizes, seed=seed, **overrides)
    meta = ckpt.CheckpointMeta(config=policy.config, normalizer=policy.normalizer,
                               camera_sizes=policy.camera_sizes, joint_names=policy.joint_names,
                               model_id=policy.model_id, training={"weights": "random-init", "seed": seed})
    return ckpt.save(path, policy.model.state_dict(), meta)
