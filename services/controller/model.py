"""The controller network (paper §4.1, Appendix A): mask ViT, condition MLPs, and the DiT noise predictor.

Shapes: B batch, H horizon, A action dim, Lh/Lw head/wrist patch tokens, Dh/Dw their widths, C hidden.
The condition sequence is [head tokens (head ⊕ mask ViT, patch-wise) | wrist tokens | state token | timestep
token]; each DiT block attends bidirectionally over the H action tokens, cross-attends to the condition and
applies an MLP. The observation part of the condition is the same for every denoising step of a chunk, so
its cross-attention keys/values are computed once (`DiT.prepare`) and only the timestep token's are computed
per step.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

from services.features.encoders import EncoderSpec, build_encoder

from .presets import ControllerConfig

TIMESTEP_FREQUENCIES = 256  # sinusoidal features of the diffusion step before its MLP
MASK_VIT_MLP_RATIO = 4.0
SUMMARY_MLP_RATIO = 4  # hidden width of the summary token's MLP / hidden
SUMMARY_MAX_INPUTS = 1 << 16
MASK_GEOMETRY_DIM = 11
# Scales a spread or a size of a few tenths of the image to order one, as the centroid and the box are.
MASK_GEOMETRY_SCALE = 5.0


def sinusoidal(positions: torch.Tensor, dim: int, max_period: float = 10000.0) -> torch.Tensor:
    """[N] → [N, dim] sin/cos features."""
    half = dim // 2
    freqs = torch.exp(-math.log(max_period) * torch.arange(half, dtype=torch.float32, device=positions.device) / half)
    angles = positions.float()[:, None] * freqs[None]
    return torch.cat([angles.cos(), angles.sin()], dim=-1)


def grid_positions(grid: int, dim: int) -> torch.Tensor:
    """Fixed 2-D sin/cos position features of a grid×grid patch layout: [grid², dim]."""
    ys, xs = torch.meshgrid(torch.arange(grid), torch.arange(grid), indexing="ij")
    return torch.cat([sinusoidal(ys.flatten(), dim // 2), sinusoidal(xs.flatten(), dim - dim // 2)], dim=-1)


def mask_geometry(mask: torch.Tensor) -> torch.Tensor:
    """Target mask [B, 1, S, S] (0..1) → [B, MASK_GEOMETRY_DIM]: present, centroid x/y, spread x/y, their
    correlation, box x0/x1/y0/y1 (image coordinates in -1..1) and √area; all zero for an empty mask."""
    m = mask[:, 0].float()
    size = m.shape[-1]
    coords = (torch.arange(size, dtype=m.dtype, device=m.device) + 0.5) * (2.0 / size) - 1.0
    mass = m.sum((1, 2))
    present = mass > 1e-6
    safe = mass.clamp_min(1e-6)
    cols, rows = m.sum(1), m.sum(2)  # [B, S] mass per x, per y
    cx, cy = (cols * coords).sum(1) / safe, (rows * coords).sum(1) / safe
    dx, dy = coords[None] - cx[:, None], coords[None] - cy[:, None]
    sx = ((cols * dx ** 2).sum(1) / safe).sqrt()
    sy = ((rows * dy ** 2).sum(1) / safe).sqrt()
    sxy = (m * dy[:, :, None] * dx[:, None, :]).sum((1, 2)) / safe / (sx * sy).clamp_min(1e-6)

    def extent(profile: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        occupied = profile > 1e-3
        low = torch.where(occupied, coords[None], torch.ones_like(profile)).amin(1)
        high = torch.where(occupied, coords[None], -torch.ones_like(profile)).amax(1)
        return low, high

    (x0, x1), (y0, y1) = extent(cols), extent(rows)
    features = torch.stack([present.to(m.dtype), cx, cy, MASK_GEOMETRY_SCALE * sx, MASK_GEOMETRY_SCALE * sy, sxy,
                            x0, x1, y0, y1, MASK_GEOMETRY_SCALE * (mass / size ** 2).sqrt()], dim=1)
    return torch.where(present[:, None], features, torch.zeros_like(features))


class MLP(nn.Sequential):
    def __init__(self, dim_in: int, hidden: int, dim_out: int) -> None:
        super().__init__(nn.Linear(dim_in, hidden), nn.GELU(approximate="tanh"), nn.Linear(hidden, dim_out))


def _heads(x: torch.Tensor, heads: int) -> torch.Tensor:
    b, n, c = x.shape
    return x.view(b, n, heads, c // heads).transpose(1, 2)


def _merge(x: torch.Tensor) -> torch.Tensor:
    b, h, n, d = x.shape
    return x.transpose(1, 2).reshape(b, n, h * d)


class SelfAttention(nn.Module):
    def __init__(self, dim: int, heads: int, dropout: float) -> None:
        super().__init__()
        self.heads, self.dropout = heads, dropout
        self.qkv = nn.Linear(dim, 3 * dim)
        self.out = nn.Linear(dim, dim)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        q, k, v = (_heads(t, self.heads) for t in self.qkv(x).chunk(3, dim=-1))
        y = F.scaled_dot_product_attention(q, k, v, dropout_p=self.dropout if self.training else 0.0)
        return self.out(_merge(y))


class CrossAttention(nn.Module):
    """Queries from the action tokens, keys/values from the condition (precomputable with `keys_values`)."""

    def __init__(self, dim: int, heads: int, dropout: float) -> None:
        super().__init__()
        self.heads, self.dropout = heads, dropout
        self.q = nn.Linear(dim, dim)
        self.kv = nn.Linear(dim, 2 * dim)
        self.out = nn.Linear(dim, dim)

    def keys_values(self, condition: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        k, v = self.kv(condition).chunk(2, dim=-1)
        return _heads(k, self.heads), _heads(v, self.heads)

    def forward(self, x: torch.Tensor, k: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
        q = _heads(self.q(x), self.heads)
        y = F.scaled_dot_product_attention(q, k, v, dropout_p=self.dropout if self.training else 0.0)
        return self.out(_merge(y))


class DiTBlock(nn.Module):
    def __init__(self, dim: int, heads: int, mlp_ratio: float, dropout: float) -> None:
        super().__init__()
        self.norm1 = nn.LayerNorm(dim)
        self.self_attn = SelfAttention(dim, heads, dropout)
        self.norm2 = nn.LayerNorm(dim)
        self.cross_attn = CrossAttention(dim, heads, dropout)
        self.norm3 = nn.LayerNorm(dim)
        self.mlp = MLP(dim, int(dim * mlp_ratio), dim)

    def forward(self, x: torch.Tensor, k: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
        x = x + self.self_attn(self.norm1(x))
        x = x + self.cross_attn(self.norm2(x), k, v)
        return x + self.mlp(self.norm3(x))


class ConditionCache:
    """Per-block cross-attention keys/values of one batch of chunks: [B, heads, Lc + 1, C/heads] each.

    The observation part is written once; the last slot belongs to the timestep token and is overwritten in
    place at every denoising step (cheaper than concatenating the whole sequence per step and block).
    """

    def __init__(self, keys_values: list[tuple[torch.Tensor, torch.Tensor]]) -> None:
        self.keys_values = keys_values

    @property
    def batch(self) -> int:
        return self.keys_values[0][0].shape[0]


class DiT(nn.Module):
    """Noise prediction ε(x_k, k | condition) for a chunk of H actions."""

    def __init__(self, config: ControllerConfig) -> None:
        super().__init__()
        c = config.hidden
        self.config = config
        self.action_in = nn.Linear(config.action_dim, c)
        self.action_pos = nn.Parameter(torch.zeros(1, config.horizon, c))
        self.time_mlp = MLP(TIMESTEP_FREQUENCIES, c, c)
        self.condition_norm = nn.LayerNorm(c)
        self.blocks = nn.ModuleList(DiTBlock(c, config.heads, config.mlp_ratio, config.attn_dropout)
                                    for _ in range(config.layers))
        self.final_norm = nn.LayerNorm(c)
        self.action_out = nn.Linear(c, config.action_dim)
        nn.init.normal_(self.action_pos, std=0.02)
        # Zero output at init: the first prediction is "no noise", a stable start for ε-prediction.
        nn.init.zeros_(self.action_out.weight)
        nn.init.zeros_(self.action_out.bias)

    def prepare(self, observation: torch.Tensor) -> ConditionCache:
        """Cross-attention K/V of the observation tokens [B, Lc, C], once per chunk."""
        cond = self.condition_norm(observation)
        cond = torch.cat([cond, cond.new_zeros(cond.shape[0], 1, cond.shape[2])], dim=1)  # timestep slot
        return ConditionCache([block.cross_attn.keys_values(cond) for block in self.blocks])

    def forward(self, noisy: torch.Tensor, timestep: torch.Tensor, observation: torch.Tensor | None = None,
                cache: ConditionCache | None = None) -> torch.Tensor:
        """noisy [B, H, A], timestep [B] → predicted noise [B, H, A]; give `observation` or its `cache`."""
        if cache is None:
            if observation is None:
                raise ValueError("DiT.forward needs the observation tokens or their ConditionCache")
            cache = self.prepare(observation)
        t_token = self.condition_norm(self.time_mlp(sinusoidal(timestep, TIMESTEP_FREQUENCIES))[:, None])
        x = self.action_in(noisy) + self.action_pos
        for block, (k, v) in zip(self.blocks, cache.keys_values):
            k_t, v_t = block.cross_attn.keys_values(t_token)
            if torch.is_grad_enabled():  # training: keep the graph functional
                k, v = torch.cat([k[:, :, :-1], k_t], dim=2), torch.cat([v[:, :, :-1], v_t], dim=2)
            else:
                k[:, :, -1:] = k_t
                v[:, :, -1:] = v_t
            x = block(x, k, v)
        return self.action_out(self.final_norm(x))


class MaskViT(nn.Module):
    """A randomly initialised ViT: target mask [B, 1, S, S] → tokens on the head encoder's grid [B, Lh, Dh]."""

    def __init__(self, spec: EncoderSpec, layers: int, heads: int) -> None:
        super().__init__()
        d = spec.token_dim
        if d % heads:
            raise ValueError(f"mask ViT width {d} (the head encoder's token width) is not divisible by "
                             f"mask_vit_heads={heads}")
        self.patch = nn.Conv2d(1, d, spec.patch_size, stride=spec.patch_size)
        self.pos = nn.Parameter(torch.zeros(1, spec.num_tokens, d))
        nn.init.normal_(self.pos, std=0.02)
        self.blocks = nn.ModuleList(nn.TransformerEncoderLayer(d, heads, int(d * MASK_VIT_MLP_RATIO), dropout=0.0,
                                                               activation="gelu", batch_first=True, norm_first=True)
                                    for _ in range(layers))
        self.norm = nn.LayerNorm(d)

    def forward(self, mask: torch.Tensor) -> torch.Tensor:
        x = self.patch(mask).flatten(2).transpose(1, 2) + self.pos
        for block in self.blocks:
            x = block(x)
        return self.norm(x)


class ObservationEncoder(nn.Module):
    """(head tokens, wrist tokens, mask, normalised state) → observation tokens [B, Lh + Lw + 1, C]."""

    def __init__(self, config: ControllerConfig, head: EncoderSpec, wrist: EncoderSpec) -> None:
        super().__init__()
        c = config.hidden
        self.mask_vit = MaskViT(head, config.mask_vit_layers, config.mask_vit_heads)
        self.head_mlp = MLP(2 * head.token_dim, c, c)
        self.wrist_mlp = MLP(wrist.token_dim, c, c)
        self.state_mlp = MLP(config.state_dim, c, c)
        flat = head.num_tokens * 2 * head.token_dim + wrist.num_tokens * wrist.token_dim + config.state_dim
        if config.summary_token and flat > SUMMARY_MAX_INPUTS:
            raise ValueError(f"summary_token: the observation flattens to {flat} values (> {SUMMARY_MAX_INPUTS}); "
                             "it is meant for small patch grids such as the CPU presets'")
        # LayerNorm first: the flattened streams have unrelated scales (descriptors, mask ViT, state).
        self.summary_mlp = (nn.Sequential(nn.LayerNorm(flat), MLP(flat, SUMMARY_MLP_RATIO * c, c))
                            if config.summary_token else None)
        # Added to the state token (and the summary token) from a zero start: a checkpoint trained without it
        # fine-tunes from exactly what it computed.
        self.geometry_mlp = (MLP(MASK_GEOMETRY_DIM, c, c * (1 + config.summary_token))
                             if config.mask_geometry else None)
        if self.geometry_mlp is not None:
            nn.init.zeros_(self.geometry_mlp[-1].weight)
            nn.init.zeros_(self.geometry_mlp[-1].bias)
        # Which stream a token comes from (learned) plus where on its patch grid it is (fixed).
        self.modality = nn.Parameter(torch.zeros(3 + config.summary_token, c))
        nn.init.normal_(self.modality, std=0.02)
        self.register_buffer("head_pos", grid_positions(head.grid, c), persistent=False)
        self.register_buffer("wrist_pos", grid_positions(wrist.grid, c), persistent=False)

    def forward(self, head_tokens: torch.Tensor, wrist_tokens: torch.Tensor, mask: torch.Tensor,
                state: torch.Tensor) -> torch.Tensor:
        dtype = self.modality.dtype
        wrist_tokens, state, mask = wrist_tokens.to(dtype), state.to(dtype), mask.to(dtype)
        head = torch.cat([head_tokens.to(dtype), self.mask_vit(mask)], dim=-1)
        state_token, summary_extra = self.state_mlp(state), 0.0
        if self.geometry_mlp is not None:
            geometry = self.geometry_mlp(mask_geometry(mask).to(dtype)).split(self.modality.shape[1], dim=1)
            state_token = state_token + geometry[0]
            summary_extra = geometry[-1] if self.summary_mlp is not None else 0.0
        tokens = [self.head_mlp(head) + self.head_pos + self.modality[0],
                  self.wrist_mlp(wrist_tokens) + self.wrist_pos + self.modality[1],
                  state_token[:, None] + self.modality[2]]
        if self.summary_mlp is not None:
            flat = torch.cat([head.flatten(1), wrist_tokens.flatten(1), state], dim=1)
            tokens.append((self.summary_mlp(flat) + summary_extra)[:, None] + self.modality[3])
        return torch.cat(tokens, dim=1)


class ControllerModel(nn.Module):
    """Everything the controller trains: observation encoder, DiT, and the image encoders when trainable.

    Frozen encoders are not submodules: their weights are not the controller's (they load from the user's
    DINOv2 directory, or have none), so they are neither counted as trainable nor stored in its checkpoint.
    """

    def __init__(self, config: ControllerConfig, head: EncoderSpec, wrist: EncoderSpec) -> None:
        super().__init__()
        self.config, self.head_spec, self.wrist_spec = config, head, wrist
        if head.input_size != wrist.input_size:
            raise ValueError(f"head and wrist encoders need one input size, got {head.input_size} and "
                             f"{wrist.input_size}")
        self.observation = ObservationEncoder(config, head, wrist)
        self.dit = DiT(config)
        self.head_encoder = build_encoder(head.encoder_id, input_size=head.input_size) if head.trainable else None
        self.wrist_encoder = (build_encoder(wrist.encoder_id, input_size=wrist.input_size)
                              if wrist.trainable else None)

    def trainable_parameters(self) -> int:
        return sum(p.numel() for p in self.parameters() if p.requires_grad)
