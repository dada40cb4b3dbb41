"""Encoder inputs of a dataset, computed once and memory-mapped for every epoch after.

Layout, `<episode>` being an episode's key, length and a hash of its recorded states:
`<cache>/<encoder>@<input px>/<dataset recipe>/<episode>.<camera>.v0.npy` holds float16 tokens [T, L, D] of a
frozen encoder's frames as recorded, `….v<k>s<seed>.npy` (k ≥ 1) its variant k with the paper's colour jitter
drawn from the seed (per episode, camera and k), so augmentation survives caching and a run with another seed
never reads the jitter drawn for another; `pixels@<px>/<recipe>/<episode>.<camera>.px.npy` the
frames of a camera whose encoder trains, resized to its input as uint8 [T, 3, S, S] (jittered afresh at every
draw: reading and resizing recorded frames cost ~6× the encoder's own step); and `<episode>.mask<px>.npy` the
target masks resized to the encoder input, area-averaged to uint8 0..255. With table covers
(`table_covers.TableCovers`) a share of the jittered token variants shows another table cover first, with a light
jitter (`augment.LightJitter`) a share another light; their directory is named after them
(`<encoder>@<px>+covers<share>+light<share>`). The recipe is a hash of how the dataset was made (its collection
settings and camera sizes), not of its episode list, so a dataset that grows keeps its cache. Files are written to
a temporary name and renamed, so an interrupted build resumes where it stopped and never leaves a partial file
under a final name. Plain .npy arrays (`allow_pickle=False`), never pickles.
"""

from __future__ import annotations

import hashlib
import os
import uuid
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from services.features.encoders import Encoder, to_pixels
from sim_robot.dataset import Dataset

from .augment import ColorJitter, LightJitter
from .data import recipe_fingerprint
from .policy import mask_pixels
from .table_covers import TableCovers

CAMERAS = ("head", "wrist")


def _save_atomic(path: Path, array: np.ndarray) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:8]}.tmp.npy")
    np.save(tmp, array, allow_pickle=False)
    os.replace(tmp, path)


class FeatureCache:
    """`encoders`: each camera's encoder; a frozen one has its tokens cached, a trainable one its input pixels."""

    def __init__(self, root: str | Path, dataset: Dataset, encoders: dict[str, Encoder], variants: int = 1,
                 jitter: ColorJitter | None = None, seed: int = 0, covers: TableCovers | None = None,
                 light: LightJitter | None = None) -> None:
        if variants < 1:
            raise ValueError(f"variants must be ≥ 1 (variant 0 is the un-augmented frames), got {variants}")
        self.dataset, self.encoders, self.variants = dataset, encoders, variants
        self.jitter = jitter or ColorJitter()
        self.seed = seed
        self.input_size = encoders["head"].spec.input_size
        self._stems: dict[int, str] = {}
        self.pixel_cameras = tuple(cam for cam in CAMERAS if encoders[cam].spec.trainable)
        if (covers is not None or light is not None) and self.pixel_cameras:
            raise ValueError(f"table covers and light jitter go into cached token variants; the "
                             f"{', '.join(self.pixel_cameras)} encoder trains (its frames are jittered per draw, "
                             "not cached in variants)")
        self.covers, self.light = covers, light
        tag = ("" if covers is None else f"+covers{covers.share:g}") + ("" if light is None else
                                                                         f"+light{light.share:g}")
        self.dirs = {cam: Path(root) / (f"pixels@{enc.spec.input_size}" if cam in self.pixel_cameras else
                                        f"{enc.spec.encoder_id.replace('/', '_').replace(':', '_')}"
                                        f"@{enc.spec.input_size}{tag}")
                     for cam, enc in encoders.items()}
        self.mask_dir = Path(root) / f"masks@{self.input_size}"

    def token_path(self, episode: int, camera: str, variant: int) -> Path:
        drawn = f"s{self.seed}" if variant else ""
        return self.dirs[camera] / f"{self._stem(episode)}.{camera}.v{variant}{drawn}.npy"

    def pixel_path(self, episode: int, camera: str) -> Path:
        return self.dirs[camera] / f"{self._stem(episode)}.{camera}.px.npy"

    def _camera_paths(self, episode: int, camera: str) -> list[Path]:
        if camera in self.pixel_cameras:
            return [self.pixel_path(episode, camera)]
        return [self.token_path(episode, camera, k) for k in range(self.variants)]

    def mask_path(self, episode: int) -> Path:
        return self.mask_dir / f"{self._stem(episode)}.mask{self.input_size}.npy"

    def _stem(self, episode: int) -> str:
        """Names an episode's files by the recipe of the dataset it was recorded in (so datasets trained together
        share the files they have when trained alone), its key, length and recorded states: a dataset recorded
        again into the same directory with the same settings has the same recipe and keys, and its episodes the
        same lengths more often than not, so only the content tells its files from the old recording's (whose
        tokens would otherwise be read against the new actions)."""
        if episode not in self._stems:
            info = self.dataset.episodes[episode]
            state = np.ascontiguousarray(self.dataset.episode(episode).state[...], dtype=np.float32)
            recipe = recipe_fingerprint(self.dataset.part_of(episode))
            self._stems[episode] = (f"{recipe}/{info.key}-{info.steps}-"
                                    f"{hashlib.sha256(state.tobytes()).hexdigest()[:8]}")
        return self._stems[episode]

    def build(self, episodes: list[int], batch: int = 32, progress: bool = True) -> None:
        todo = [i for i in episodes if not self._complete(i)]
        for i in tqdm(todo, desc="feature cache", unit="episode", disable=not progress, dynamic_ncols=True):
            self._build_episode(i, batch)

    def _complete(self, episode: int) -> bool:
        files = [self.mask_path(episode)] + [f for c in CAMERAS for f in self._camera_paths(episode, c)]
        return all(f.is_file() for f in files)

    @torch.inference_mode()
    def _build_episode(self, episode: int, batch: int) -> None:
        ep = self.dataset.episode(episode)
        if not self.mask_path(episode).is_file():
            masks = mask_pixels(np.asarray(ep.mask[...]), self.input_size)[:, 0]
            _save_atomic(self.mask_path(episode), (masks * 255).round().to(torch.uint8).numpy())
        for camera in CAMERAS:
            if all(f.is_file() for f in self._camera_paths(episode, camera)):
                continue  # only the files still missing cost a read of the recorded frames
            frames = np.asarray(getattr(ep, camera)[...])
            if camera in self.pixel_cameras:
                pixels = to_pixels(frames, self.input_size)
                _save_atomic(self.pixel_path(episode, camera), (pixels * 255).round().to(torch.uint8).numpy())
                continue
            encoder = self.encoders[camera]
            for k in range(self.variants):
                path = self.token_path(episode, camera, k)
                if path.is_file():
                    continue
                generator = torch.Generator().manual_seed(self.seed * 1_000_003 + episode * 101 + k * 7
                                                          + CAMERAS.index(camera))
                shown = frames
                rng = np.random.default_rng([self.seed, episode, k])  # both cameras: the same cover
                if k and self.covers is not None and rng.uniform() < self.covers.share:
                    shown = self.covers(frames, np.asarray(getattr(ep, f"{camera}_table")[...]), rng)
                light_rng = np.random.default_rng([self.seed, episode, k, 1])  # both cameras: the same light
                light = None
                if k and self.light is not None and light_rng.uniform() < self.light.share:
                    light = self.light.illumination(light_rng, self.input_size)
                out = []
                for s in range(0, len(frames), batch):
                    pixels = to_pixels(shown[s:s + batch], self.input_size)
                    if light is not None:
                        pixels = (pixels * light).clamp_(0.0, 1.0)
                    if k:
                        pixels = self.jitter(pixels, generator)
                    out.append(encoder(pixels).to(torch.float16).numpy())
                _save_atomic(path, np.concatenate(out))

    def open(self, episodes: list[int]) -> "CachedFeatures":
        return CachedFeatures(
            tokens={cam: [[np.load(f, mmap_mode="r", allow_pickle=False) for f in self._camera_paths(i, cam)]
                          for i in episodes] for cam in CAMERAS},
            masks=[np.load(self.mask_path(i), mmap_mode="r", allow_pickle=False) for i in episodes],
            pixel_cameras=self.pixel_cameras, variants=self.variants)


class CachedFeatures:
    """Memory-mapped cache of a list of episodes; indexed by position in that list."""

    def __init__(self, tokens: dict[str, list[list[np.ndarray]]], masks: list[np.ndarray],
                 pixel_cameras: tuple[str, ...] = (), variants: int = 1) -> None:
        self.tokens, self.masks, self.pixel_cameras, self.variants = tokens, masks, pixel_cameras, variants

    def gather(self, camera: str, positions: np.ndarray, steps: np.ndarray, variants: np.ndarray) -> torch.Tensor:
        """Frozen cameras: float16 tokens [B, L, D] of the given variants; pixel cameras: float [B, 3, S, S] in
        0..1 (the variants do not apply)."""
        if camera in self.pixel_cameras:
            px = np.stack([self.tokens[camera][p][0][t] for p, t in zip(positions, steps)])
            return torch.from_numpy(px).float().div_(255.0)
        return torch.from_numpy(np.stack([self.tokens[camera][p][v][t]
                                          for p, t, v in zip(positions, steps, variants)]))

    def gather_masks(self, positions: np.ndarray, steps: np.ndarray) -> torch.Tensor:
        """[B, 1, S, S] float in 0..1."""
        m = np.stack([self.masks[p][t] for p, t in zip(positions, steps)])
        return torch.from_numpy(m).float().div_(255.0)[:, None]
