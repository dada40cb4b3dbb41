"""The diffusion process around the DiT: the paper's DDIM scheduler, Immiscible noise assignment, sampling."""

from __future__ import annotations

from typing import Sequence

import numpy as np
import torch
from diffusers import DDIMScheduler
from scipy.optimize import linear_sum_assignment

from .model import DiT
from .presets import ControllerConfig


def make_scheduler(config: ControllerConfig) -> DDIMScheduler:
    return DDIMScheduler(num_train_timesteps=config.train_steps, beta_start=config.beta_start,
                         beta_end=config.beta_end, beta_schedule=config.beta_schedule,
                         clip_sample=config.clip_sample, set_alpha_to_one=config.set_alpha_to_one,
                         steps_offset=config.steps_offset, prediction_type=config.prediction_type)


def immiscible_noise(data: torch.Tensor, noise: torch.Tensor) -> torch.Tensor:
    """Immiscible Diffusion: reorder a batch of noise so that each sample gets a nearby noise draw.

    Solves the linear assignment between data and noise samples that minimises the total squared distance
    (Hungarian method); each noise draw stays a standard Gaussian, only the pairing changes.
    """
    flat_data = data.detach().reshape(data.shape[0], -1).float()
    flat_noise = noise.detach().reshape(noise.shape[0], -1).float()
    cost = torch.cdist(flat_data, flat_noise).pow(2).cpu().numpy()
    rows, cols = linear_sum_assignment(cost)
    order = np.empty_like(cols)
    order[rows] = cols
    return noise[torch.as_tensor(order, device=noise.device)]


def initial_noise(batch: int, horizon: int, action_dim: int, seeds: Sequence[int | None],
                  device: torch.device | str = "cpu") -> torch.Tensor:
    """[B, H, A] standard normal; a sample with a seed gets the same noise whatever else is in its batch."""
    out = torch.empty(batch, horizon, action_dim)
    for i in range(batch):
        seed = seeds[i] if i < len(seeds) else None
        generator = torch.Generator().manual_seed(int(seed)) if seed is not None else None
        out[i] = torch.randn(horizon, action_dim, generator=generator)
    return out.to(device)


@torch.no_grad()
def sample(dit: DiT, observation: torch.Tensor, scheduler: DDIMScheduler, noise: torch.Tensor,
           steps: int) -> torch.Tensor:
    """DDIM (η = 0) from `noise` [B, H, A] to a normalised chunk, the condition's K/V computed once."""
    cache = dit.prepare(observation)
    scheduler.set_timesteps(steps, device=noise.device)
    x = noise
    for t in scheduler.timesteps:
        eps = dit(x, t.expand(x.shape[0]).to(noise.device), cache=cache)
        x = scheduler.step(eps, t, x).prev_sample
    return x
