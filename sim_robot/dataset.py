"""Demonstration datasets on disk: a JSON manifest plus one zarr v3 group per episode (docs/dataset.md).

The controller reads datasets through this module and never imports the emulator, so nothing here may import
mujoco or any emulator module (a test checks it). Opening a dataset reads the manifest only; episode arrays
are zarr arrays read frame by frame on indexing, which is what a PyTorch dataset needs for random (episode, t)
access. Writing is append-only and atomic: an episode is written into a staging directory, renamed into
place, and only then listed in the manifest (itself replaced atomically), so an interrupted collection never
leaves a half-written episode listed, and the next writer removes whatever it left behind.
"""

from __future__ import annotations

import fcntl
import json
import os
import shutil
import uuid
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import zarr
from zarr.codecs import ZstdCodec

from sim_robot.spec import ROBOT, STATE_DIM

FORMAT = "dexgrasp-demonstrations"
FORMAT_VERSION = 1
MANIFEST = "manifest.json"
EPISODES_DIR = "episodes"
STAGING_DIR = ".staging"  # inside the dataset so that the final rename never crosses file systems
LOCK_FILE = ".lock"
SCENE_FILE = "scene.json"
CAMERAS: tuple[str, ...] = tuple(c.name for c in ROBOT.cameras)
DEFAULT_RESOLUTION = (ROBOT.camera("head").width, ROBOT.camera("head").height)

# Measured on rendered episodes (docs/dataset.md): zstd level 3 gives ~25x on emulator images at about
# 1/3 of the write time of Blosc-zstd with byte shuffle, and reads a frame in ~2 ms.
IMAGE_CODEC = ZstdCodec(level=3)
LOW_DIM_CODEC = ZstdCodec(level=3)

# name -> (dtype, per-step shape given the head/wrist sizes, description). The one place the layout lives.
ARRAYS: dict[str, tuple[str, str]] = {
    "head": ("uint8", "head RGB image [T, H, W, 3] of the head camera"),
    "wrist": ("uint8", "wrist RGB image [T, H, W, 3] of the wrist camera"),
    "state": ("float32", f"measured joint values [T, {STATE_DIM}] before the step's action, spec joint order"),
    "action": ("float32", f"commanded joint targets [T, {STATE_DIM}] held for one control period"),
    "mask": ("bool", "ground-truth target mask [T, H, W] in the head image"),
    "head_table": ("bool", "where the table top is seen [T, H, W] in the head image (optional)"),
    "wrist_table": ("bool", "where the table top is seen [T, H, W] in the wrist image (optional)"),
}
IMAGE_ARRAYS = ("head", "wrist", "mask", "head_table", "wrist_table")
# Recorded only on request (`collect(table_masks=True)`): what an augmentation needs to lay other table covers
# under the objects without a new recording per cover.
OPTIONAL_ARRAYS = ("head_table", "wrist_table")


class DatasetError(RuntimeError):
    """A dataset on disk is missing, malformed, or incompatible with what the caller asked for."""


@dataclass(frozen=True)
class EpisodeInfo:
    """One complete episode as listed in the manifest."""

    index: int  # position in the dataset, 0..len-1
    key: str  # directory name under episodes/
    scene_id: str
    split: str
    target: str
    steps: int
    success: bool
    extra: dict[str, Any] = field(default_factory=dict)  # recorder's bookkeeping (attempt, seed, ...)

    def to_json(self) -> dict[str, Any]:
        return {"key": self.key, "scene_id": self.scene_id, "split": self.split, "target": self.target,
                "steps": self.steps, "success": self.success, **self.extra}

    @classmethod
    def from_json(cls, index: int, data: Mapping[str, Any]) -> "EpisodeInfo":
        known = {"key", "scene_id", "split", "target", "steps", "success"}
        try:
            return cls(index=index, key=str(data["key"]), scene_id=str(data["scene_id"]), split=str(data["split"]),
                       target=str(data["target"]), steps=int(data["steps"]), success=bool(data["success"]),
                       extra={k: v for k, v in data.items() if k not in known})
        except KeyError as exc:
            raise DatasetError(f"manifest episode #{index} lacks field {exc.args[0]!r}: {dict(data)}") from None


@dataclass
class EpisodeData:
    """One episode in memory, ready to write: T steps of both images, state, action and target mask."""

    head: np.ndarray
    wrist: np.ndarray
    state: np.ndarray
    action: np.ndarray
    mask: np.ndarray
    scene: dict[str, Any]  # the scene as JSON data (the scene file format)
    scene_id: str
    split: str
    target: str
    success: bool = True
    extra: dict[str, Any] = field(default_factory=dict)
    head_table: np.ndarray | None = None
    wrist_table: np.ndarray | None = None

    def __post_init__(self) -> None:
        self.head = np.ascontiguousarray(self.head, dtype=np.uint8)
        self.wrist = np.ascontiguousarray(self.wrist, dtype=np.uint8)
        self.state = np.ascontiguousarray(self.state, dtype=np.float32)
        self.action = np.ascontiguousarray(self.action, dtype=np.float32)
        self.mask = np.ascontiguousarray(self.mask, dtype=bool)
        t = self.state.shape[0]
        want = {"state": (t, STATE_DIM), "action": (t, STATE_DIM)}
        for name, shape in want.items():
            if getattr(self, name).shape != shape:
                raise ValueError(f"episode {self.scene_id!r}: {name} must have shape {shape}, "
                                 f"got {getattr(self, name).shape}")
        for name in ("head", "wrist"):
            a = getattr(self, name)
            if a.ndim != 4 or a.shape[0] != t or a.shape[3] != 3:
                raise ValueError(f"episode {self.scene_id!r}: {name} must be [T={t}, H, W, 3] RGB, got {a.shape}")
        if self.mask.shape != self.head.shape[:3]:
            raise ValueError(f"episode {self.scene_id!r}: mask must match the head image {self.head.shape[:3]}, "
                             f"got {self.mask.shape}")
        if (self.head_table is None) != (self.wrist_table is None):
            raise ValueError(f"episode {self.scene_id!r}: give both table masks or neither")
        for name in OPTIONAL_ARRAYS:
            a = getattr(self, name)
            if a is None:
                continue
            a = np.ascontiguousarray(a, dtype=bool)
            setattr(self, name, a)
            image = getattr(self, name.removesuffix("_table"))
            if a.shape != image.shape[:3]:
                raise ValueError(f"episode {self.scene_id!r}: {name} must match its image {image.shape[:3]}, "
                                 f"got {a.shape}")
        if t == 0:
            raise ValueError(f"episode {self.scene_id!r} has no steps")

    @property
    def steps(self) -> int:
        return int(self.state.shape[0])

    @property
    def camera_sizes(self) -> dict[str, tuple[int, int]]:
        return {"head": (self.head.shape[2], self.head.shape[1]), "wrist": (self.wrist.shape[2], self.wrist.shape[1])}


# ------------------------------------------------------------------------------------------------ writing
def write_episode(directory: str | Path, data: EpisodeData) -> None:
    """Write one episode as a zarr v3 group at `directory` (which must not exist yet).

    Images and masks are chunked one frame per chunk and sharded one shard per array, so an episode is a
    handful of files yet any single frame is read without decompressing the others.
    """
    directory = Path(directory)
    if directory.exists():
        raise DatasetError(f"{directory}: episode directory already exists")
    group = zarr.open_group(str(directory), mode="w-", zarr_format=3)
    for name, (dtype, _) in ARRAYS.items():
        a: np.ndarray | None = getattr(data, name)
        if a is None:
            continue
        if name in IMAGE_ARRAYS:
            chunks, shards, codec = (1, *a.shape[1:]), a.shape, IMAGE_CODEC
        else:
            chunks, shards, codec = a.shape, None, LOW_DIM_CODEC
        arr = group.create_array(name, shape=a.shape, dtype=dtype, chunks=chunks, shards=shards,
                                 compressors=[codec], fill_value=0)
        arr[...] = a
    group.attrs.update({"scene_id": data.scene_id, "split": data.split, "target": data.target,
                        "steps": data.steps, "success": data.success, **data.extra})
    (directory / SCENE_FILE).write_text(json.dumps(data.scene, indent=1) + "\n")


def _write_json_atomic(path: Path, data: Any) -> None:
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:8]}.tmp")
    with open(tmp, "w") as f:
        json.dump(data, f, indent=1)
        f.write("\n")
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def _new_manifest(camera_sizes: Mapping[str, tuple[int, int]], collection: Mapping[str, Any]) -> dict[str, Any]:
    return {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "robot": {"name": ROBOT.name, "joint_names": list(ROBOT.joint_names), "control_hz": ROBOT.control_hz},
        "camera_sizes": {name: list(size) for name, size in camera_sizes.items()},
        "arrays": {name: {"dtype": dtype, "description": desc} for name, (dtype, desc) in ARRAYS.items()
                   if name not in OPTIONAL_ARRAYS},
        "optional_arrays": {name: {"dtype": ARRAYS[name][0], "description": ARRAYS[name][1]}
                            for name in OPTIONAL_ARRAYS},
        "collection": dict(collection),
        "episodes": [],
        "failures": [],
    }


class DatasetWriter:
    """Appends episodes to a dataset directory (created if absent); one writer per dataset at a time.

    Opening cleans up after an interrupted writer: staged episodes and episode directories that never made
    it into the manifest are deleted. `collection` describes how the data is made (split, seed, ...); reopening
    with a different one is refused so that a resumed collection cannot silently mix two recipes.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        camera_sizes: Mapping[str, tuple[int, int]],
        collection: Mapping[str, Any] | None = None,
    ) -> None:
        self.path = Path(path)
        self.path.mkdir(parents=True, exist_ok=True)
        self._lock = open(self.path / LOCK_FILE, "a")
        try:
            fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self._lock.close()
            raise DatasetError(f"{self.path}: another process is writing this dataset") from None
        try:
            self._open(camera_sizes, dict(collection or {}))
        except BaseException:
            self.close()
            raise

    def _open(self, camera_sizes: Mapping[str, tuple[int, int]], collection: dict[str, Any]) -> None:
        sizes = {name: (int(w), int(h)) for name, (w, h) in camera_sizes.items()}
        if sorted(sizes) != sorted(CAMERAS):
            raise ValueError(f"camera_sizes must name the cameras {CAMERAS}, got {sorted(sizes)}")
        manifest_path = self.path / MANIFEST
        if manifest_path.exists():
            self.manifest = _read_manifest(self.path)
            have = {k: tuple(v) for k, v in self.manifest["camera_sizes"].items()}
            if have != sizes:
                raise DatasetError(f"{self.path}: recorded at {have}, cannot append episodes at {sizes}")
            if self.manifest["collection"] != json.loads(json.dumps(collection)):
                raise DatasetError(f"{self.path}: collected with {self.manifest['collection']}, "
                                   f"refusing to continue with {collection}")
        else:
            self.manifest = _new_manifest(sizes, collection)
            _write_json_atomic(manifest_path, self.manifest)
        (self.path / EPISODES_DIR).mkdir(exist_ok=True)
        self._recover()

    def _recover(self) -> None:
        shutil.rmtree(self.path / STAGING_DIR, ignore_errors=True)
        (self.path / STAGING_DIR).mkdir()
        listed = {e["key"] for e in self.manifest["episodes"]}
        for d in (self.path / EPISODES_DIR).iterdir():
            if d.name not in listed:
                # Renamed into place but the manifest update never happened: not part of the dataset.
                shutil.rmtree(d) if d.is_dir() else d.unlink()
        missing = sorted(k for k in listed if not (self.path / EPISODES_DIR / k).is_dir())
        if missing:
            raise DatasetError(f"{self.path}: manifest lists episodes whose directories are gone: {missing[:5]}")
        self._ready = True

    # ------------------------------------------------------------------------------------------ appending
    @property
    def episodes(self) -> list[EpisodeInfo]:
        return [EpisodeInfo.from_json(i, e) for i, e in enumerate(self.manifest["episodes"])]

    @property
    def failures(self) -> list[dict[str, Any]]:
        return list(self.manifest["failures"])

    def staging_dir(self) -> Path:
        """A fresh path under the dataset for `write_episode`; pass it to `commit` afterwards."""
        return self.path / STAGING_DIR / uuid.uuid4().hex

    def commit(self, staged: str | Path) -> EpisodeInfo:
        """Move a staged episode into the dataset and list it in the manifest."""
        staged = Path(staged)
        if staged.parent != self.path / STAGING_DIR:
            raise DatasetError(f"{staged}: not a staging directory of {self.path}")
        attrs = dict(zarr.open_group(str(staged), mode="r").attrs)
        index = len(self.manifest["episodes"])
        key = f"episode_{index:06d}"
        os.replace(staged, self.path / EPISODES_DIR / key)
        entry = {"key": key, **attrs}
        self.manifest["episodes"].append(entry)
        _write_json_atomic(self.path / MANIFEST, self.manifest)
        return EpisodeInfo.from_json(index, entry)

    def append(self, data: EpisodeData) -> EpisodeInfo:
        """Write and commit one episode; the camera sizes must match the dataset's."""
        want = {k: tuple(v) for k, v in self.manifest["camera_sizes"].items()}
        if data.camera_sizes != want:
            raise DatasetError(f"{self.path}: episode images are {data.camera_sizes}, dataset records {want}")
        staged = self.staging_dir()
        try:
            write_episode(staged, data)
        except BaseException:
            shutil.rmtree(staged, ignore_errors=True)
            raise
        return self.commit(staged)

    def discard(self, staged: str | Path) -> None:
        shutil.rmtree(staged, ignore_errors=True)

    def record_failure(self, failure: Mapping[str, Any]) -> None:
        """Note a failed attempt (not stored as an episode) so the dataset says how many demos failed."""
        self.manifest["failures"].append(dict(failure))
        _write_json_atomic(self.path / MANIFEST, self.manifest)

    def close(self) -> None:
        if self._lock.closed:
            return
        if getattr(self, "_ready", False):
            shutil.rmtree(self.path / STAGING_DIR, ignore_errors=True)
        fcntl.flock(self._lock, fcntl.LOCK_UN)
        self._lock.close()

    def __enter__(self) -> "DatasetWriter":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# ------------------------------------------------------------------------------------------------ reading
def _read_manifest(path: Path) -> dict[str, Any]:
    manifest_path = path / MANIFEST
    if not manifest_path.is_file():
        raise DatasetError(f"{path}: not a dexgrasp dataset (no {MANIFEST})")
    try:
        manifest = json.loads(manifest_path.read_text())
    except json.JSONDecodeError as exc:
        raise DatasetError(f"{manifest_path}: not valid JSON: {exc}") from None
    if manifest.get("format") != FORMAT:
        raise DatasetError(f"{manifest_path}: format is {manifest.get('format')!r}, expected {FORMAT!r}")
    if manifest.get("format_version") != FORMAT_VERSION:
        raise DatasetError(f"{manifest_path}: format version {manifest.get('format_version')!r} is not supported "
                           f"(this reader knows version {FORMAT_VERSION})")
    names = manifest.get("robot", {}).get("joint_names")
    if names != list(ROBOT.joint_names):
        raise DatasetError(f"{manifest_path}: recorded for joints {names}, this robot has {list(ROBOT.joint_names)}")
    return manifest


class Episode:
    """One episode's arrays, opened lazily; indexing an array (`ep.head[t]`) reads only what it touches."""

    def __init__(self, root: Path, info: EpisodeInfo) -> None:
        self.info = info
        self.path = root / EPISODES_DIR / info.key
        self._group: zarr.Group | None = None
        self._arrays: dict[str, zarr.Array] = {}

    def _array(self, name: str) -> zarr.Array:
        arr = self._arrays.get(name)
        if arr is None:
            if self._group is None:
                try:
                    self._group = zarr.open_group(str(self.path), mode="r", zarr_format=3)
                except FileNotFoundError as exc:
                    raise DatasetError(f"{self.path}: episode {self.info.key} is missing on disk") from exc
            if name in OPTIONAL_ARRAYS and name not in self._group:
                raise DatasetError(f"{self.path}: episode {self.info.key} has no {name} (record it with "
                                   "table masks: `dexgrasp collect --table-masks`)")
            arr = self._group[name]
            if arr.shape[0] != self.info.steps:
                raise DatasetError(f"{self.path}/{name}: {arr.shape[0]} steps, manifest says {self.info.steps}")
            self._arrays[name] = arr
        return arr

    @property
    def head(self) -> zarr.Array:
        return self._array("head")

    @property
    def wrist(self) -> zarr.Array:
        return self._array("wrist")

    @property
    def state(self) -> zarr.Array:
        return self._array("state")

    @property
    def action(self) -> zarr.Array:
        return self._array("action")

    @property
    def mask(self) -> zarr.Array:
        return self._array("mask")

    @property
    def head_table(self) -> zarr.Array:
        return self._array("head_table")

    @property
    def wrist_table(self) -> zarr.Array:
        return self._array("wrist_table")

    @cached_property
    def has_table_masks(self) -> bool:
        return all(self._present(name) for name in OPTIONAL_ARRAYS)

    def _present(self, name: str) -> bool:
        try:
            self._array(name)
        except DatasetError:
            return False
        return True

    def _names(self) -> list[str]:
        return [n for n in ARRAYS if n not in OPTIONAL_ARRAYS or self.has_table_masks]

    @property
    def scene(self) -> dict[str, Any]:
        """The scene as JSON data; `sim_robot.scene.parse_scenes` turns it back into a Scene."""
        return json.loads((self.path / SCENE_FILE).read_text())

    def __len__(self) -> int:
        return self.info.steps

    def step(self, t: int) -> dict[str, np.ndarray]:
        """All arrays at one step t (negative t counts from the end)."""
        if not -self.info.steps <= t < self.info.steps:
            raise IndexError(f"episode {self.info.key} has {self.info.steps} steps, asked for t={t}")
        return {name: np.asarray(self._array(name)[t]) for name in self._names()}

    def load(self) -> dict[str, np.ndarray]:
        """Every array in memory."""
        return {name: np.asarray(self._array(name)[...]) for name in self._names()}


class Dataset:
    """A dataset directory, read-only. Opening reads the manifest and nothing else.

    `limit`: only the first `limit` episodes (recording order) — e.g. to train on the part of a grown recording
    that an earlier run used."""

    def __init__(self, path: str | Path, limit: int | None = None) -> None:
        self.path = Path(path)
        self.manifest = _read_manifest(self.path)
        if limit is not None:
            if limit < 1:
                raise DatasetError(f"{self.path}: episode limit must be ≥ 1, got {limit}")
            self.manifest = {**self.manifest, "episodes": self.manifest["episodes"][:limit]}
        self.episodes: list[EpisodeInfo] = [EpisodeInfo.from_json(i, e)
                                            for i, e in enumerate(self.manifest["episodes"])]
        lengths = np.array([e.steps for e in self.episodes], dtype=np.int64)
        # ends[i] is the global index one past episode i's last step: (episode, t) <-> global step index.
        self._ends = np.cumsum(lengths)
        self._open: dict[int, Episode] = {}

    def __len__(self) -> int:
        return len(self.episodes)

    def __iter__(self) -> Iterator[Episode]:
        return (self.episode(i) for i in range(len(self)))

    def __getstate__(self) -> dict[str, Any]:
        # Open zarr handles stay in the process that made them (PyTorch DataLoader workers re-open).
        state = self.__dict__.copy()
        state["_open"] = {}
        return state

    @property
    def camera_sizes(self) -> dict[str, tuple[int, int]]:
        return {k: (int(v[0]), int(v[1])) for k, v in self.manifest["camera_sizes"].items()}

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(self.manifest["robot"]["joint_names"])

    @property
    def control_hz(self) -> float:
        return float(self.manifest["robot"]["control_hz"])

    @property
    def collection(self) -> dict[str, Any]:
        return dict(self.manifest["collection"])

    @property
    def failures(self) -> list[dict[str, Any]]:
        return list(self.manifest["failures"])

    @property
    def total_steps(self) -> int:
        return int(self._ends[-1]) if len(self._ends) else 0

    def episode(self, i: int) -> Episode:
        if not -len(self) <= i < len(self):
            raise IndexError(f"{self.path}: {len(self)} episodes, asked for #{i}")
        i %= len(self)
        ep = self._open.get(i)
        if ep is None:
            ep = self._open[i] = Episode(self.path, self.episodes[i])
        return ep

    def part_of(self, i: int) -> "Dataset":
        """The dataset directory episode i was recorded in (this one; a union's member)."""
        return self

    def steps(self) -> np.ndarray:
        """(total_steps, 2) int64 array of (episode, t) for every step, in global step order."""
        lengths = np.diff(self._ends, prepend=0)
        ep = np.repeat(np.arange(len(self), dtype=np.int64), lengths)
        t = np.arange(self.total_steps, dtype=np.int64) - np.repeat(self._ends - lengths, lengths)
        return np.stack([ep, t], axis=1)

    def locate(self, index: int) -> tuple[int, int]:
        """(episode, t) of a global step index in 0..total_steps-1."""
        if not 0 <= index < self.total_steps:
            raise IndexError(f"{self.path}: {self.total_steps} steps, asked for step {index}")
        ep = int(np.searchsorted(self._ends, index, side="right"))
        start = int(self._ends[ep - 1]) if ep else 0
        return ep, index - start

    def global_index(self, episode: int, t: int) -> int:
        start = int(self._ends[episode - 1]) if episode else 0
        if not 0 <= t < self.episodes[episode].steps:
            raise IndexError(f"episode {episode} has {self.episodes[episode].steps} steps, asked for t={t}")
        return start + t

    def step(self, episode: int, t: int) -> dict[str, np.ndarray]:
        """All arrays of one step without reading the rest of the episode."""
        return self.episode(episode).step(t)

    def disk_bytes(self) -> int:
        """Bytes of all files under the dataset directory."""
        return sum(f.stat().st_size for f in self.path.rglob("*") if f.is_file())


class DatasetUnion(Dataset):
    """Several datasets read as one, episodes in the order given (the first dataset's, then the next's) — e.g.
    the expert's demonstrations and corrections recorded from a learnt policy's states (`collect --takeover`).
    Their cameras, robot and control rate must agree. `limit` applies to the union."""

    def __init__(self, paths: Sequence[str | Path], limit: int | None = None) -> None:
        if len(paths) < 2:
            raise DatasetError(f"a union needs at least two datasets, got {list(map(str, paths))}")
        self.parts = [Dataset(p) for p in paths]
        first = self.parts[0]
        for part in self.parts[1:]:
            for what in ("camera_sizes", "robot"):
                if part.manifest[what] != first.manifest[what]:
                    raise DatasetError(f"{part.path}: {what} {part.manifest[what]} differ from {first.path}'s "
                                       f"{first.manifest[what]}: these datasets cannot be trained on together")
        # Episode i of the union: (which part, its index in that part).
        self._where = [(k, i) for k, part in enumerate(self.parts) for i in range(len(part))]
        if limit is not None:
            if limit < 1:
                raise DatasetError(f"episode limit must be ≥ 1, got {limit}")
            self._where = self._where[:limit]
        self.path = first.path
        self.manifest = {**first.manifest,
                         "collection": {"union": [{"path": str(Path(p.path).resolve()), **p.collection}
                                                  for p in self.parts]},
                         "episodes": [self.parts[k].manifest["episodes"][i] for k, i in self._where],
                         "failures": [f for p in self.parts for f in p.failures]}
        self.episodes = [EpisodeInfo.from_json(j, e) for j, e in enumerate(self.manifest["episodes"])]
        self._ends = np.cumsum(np.array([e.steps for e in self.episodes], dtype=np.int64))
        self._open = {}

    def episode(self, i: int) -> Episode:
        if not -len(self) <= i < len(self):
            raise IndexError(f"union of {[str(p.path) for p in self.parts]}: {len(self)} episodes, asked for #{i}")
        k, local = self._where[i % len(self)]
        return self.parts[k].episode(local)

    def part_of(self, i: int) -> Dataset:
        return self.parts[self._where[i % len(self)][0]]

    def disk_bytes(self) -> int:
        return sum(p.disk_bytes() for p in self.parts)
