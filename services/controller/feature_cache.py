"""Frozen-encoder features of a dataset, computed once and memory-mapped for every epoch after.

Layout: `<cache>/<encoder>@<input px>/<dataset recipe>/<episode key>-<steps>.<camera>.v<k>.npy` holds float16 tokens
[T, L, D] of variant k — k = 0 the frames as recorded, k ≥ 1 with the paper's colour jitter (seeded per
episode, camera and k), so augmentation survives caching — and `<episode key>.mask<px>.npy` the target masks
resized to the encoder input, area-averaged to uint8 0..255. The recipe is a hash of how the dataset was made
(its collection settings and camera sizes), not of its episode list, so a dataset that grows keeps its cache. Files are written to a temporary name and
renamed, so an interrupted build resumes where it stopped and never leaves a partial file under a final name.
Plain .npy arrays (`allow_pickle=False`), never pickles.
"""

from __future__ import annotations

import os
import uuid
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from services.features.encoders import Encoder, to_pixels
from sim_robot.dataset import Dataset

from .augment import ColorJitter
from .data import recipe_fingerprint
from .policy import mask_pixels

CAMERAS = ("head", "wrist")


def _save_atomic(path: Path, array: np.ndarray) -> None:
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:8]}.tmp.npy")
    np.save(tmp, array, allow_pickle=False)
    os.replace(tmp, path)


class FeatureCache:
    def __init__(self, root: str | Path, dataset: Dataset, encoders: dict[str, Encoder], variants: int = 1,
                 jitter: ColorJitter | None = None, seed: int = 0) -> None:
        if variants < 1:
            raise ValueError(f"variants must be ≥ 1 (variant 0 is the un-augmented frames), got {variants}")
        self.dataset, self.encoders, self.variants = dataset, encoders, variants
        self.jitter = jitter or ColorJitter()
        self.seed = seed
        self.input_size = encoders["head"].spec.input_size
        self.fingerprint = recipe_fingerprint(dataset)
        self.dirs = {cam: Path(root) / f"{enc.spec.encoder_id.replace('/', '_').replace(':', '_')}"
                     f"@{enc.spec.input_size}" / self.fingerprint for cam, enc in encoders.items()}
        self.mask_dir = Path(root) / f"masks@{self.input_size}" / self.fingerprint

    def token_path(self, episode: int, camera: str, variant: int) -> Path:
        return self.dirs[camera] / f"{self._stem(episode)}.{camera}.v{variant}.npy"

    def mask_path(self, episode: int) -> Path:
        return self.mask_dir / f"{self._stem(episode)}.mask{self.input_size}.npy"

    def _stem(self, episode: int) -> str:
        info = self.dataset.episodes[episode]
        return f"{info.key}-{info.steps}"

    def build(self, episodes: list[int], batch: int = 32, progress: bool = True) -> None:
        for d in (*self.dirs.values(), self.mask_dir):
            d.mkdir(parents=True, exist_ok=True)
        todo = [i for i in episodes if not self._complete(i)]
        for i in tqdm(todo, desc="feature cache", unit="episode", disable=not progress, dynamic_ncols=True):
            self._build_episode(i, batch)

    def _complete(self, episode: int) -> bool:
        files = [self.mask_path(episode)] + [self.token_path(episode, c, k) for c in CAMERAS
                                             for k in range(self.variants)]
        return all(f.is_file() for f in files)

    @torch.inference_mode()
    def _build_episode(self, episode: int, batch: int) -> None:
        ep = self.dataset.episode(episode)
        if not self.mask_path(episode).is_file():
            masks = mask_pixels(np.asarray(ep.mask[...]), self.input_size)[:, 0]
            _save_atomic(self.mask_path(episode), (masks * 255).round().to(torch.uint8).numpy())
        for camera in CAMERAS:
            frames = np.asarray(getattr(ep, camera)[...])
            encoder = self.encoders[camera]
            for k in range(self.variants):
                path = self.token_path(episode, camera, k)
                if path.is_file():
                    continue
                generator = torch.Generator().manual_seed(self.seed * 1_000_003 + episode * 101 + k * 7
                                                          + CAMERAS.index(camera))
                out = []
                for s in range(0, len(frames), batch):
                    pixels = to_pixels(frames[s:s + batch], self.input_size)
                    if k:
                        pixels = self.jitter(pixels, generator)
                    out.append(encoder(pixels).to(torch.float16).numpy())
                _save_atomic(path, np.concatenate(out))

    def open(self, episodes: list[int]) -> "CachedFeatures":
        return CachedFeatures(
            tokens={cam: [[np.load(self.token_path(i, cam, k), mmap_mode="r", allow_pickle=False)
                           for k in range(self.variants)] for i in episodes] for cam in CAMERAS},
            masks=[np.load(self.mask_path(i), mmap_mode="r", allow_pickle=False) for i in episodes])


class CachedFeatures:
    """Memory-mapped cache of a list of episodes; indexed by position in that list."""

    def __init__(self, tokens: dict[str, list[list[np.ndarray]]], masks: list[np.ndarray]) -> None:
        self.tokens, self.masks = tokens, masks

    @property
    def variants(self) -> int:
        return len(self.tokens["head"][0])

    def gather(self, camera: str, positions: np.ndarray, steps: np.ndarray, variants: np.ndarray) -> torch.Tensor:
        return torch.from_numpy(np.stack([self.tokens[camera][p][v][t]
                                          for p, t, v in zip(positions, steps, variants)]))

    def gather_masks(self, positions: np.ndarray, steps: np.ndarray) -> torch.Tensor:
        """[B, 1, S, S] float in 0..1."""
        m = np.stack([self.masks[p][t] for p, t in zip(positions, steps)])
        return torch.from_numpy(m).float().div_(255.0)[:, None]
