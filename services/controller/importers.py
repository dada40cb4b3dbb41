"""Importers of external demonstration layouts into the dexgrasp dataset format (docs/controller.md).

The paper code's zarr replay buffer: `data/action [N, 13]`, `data/right_state [N, 13]`, `data/rgbm [N, H, W, 4]`
(head RGB with the target mask as a 4th channel, nonzero = target), `data/right_cam_img [N, H, W, 3]` (wrist
RGB) and `meta/episode_ends [E]` (cumulative step counts, so episode i spans ends[i-1]..ends[i]).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import zarr

from dexgrasp_client.errors import InvalidArgument
from sim_robot.dataset import DatasetWriter, EpisodeData

PAPER_ARRAYS = ("data/action", "data/right_state", "data/rgbm", "data/right_cam_img", "meta/episode_ends")


def _open(root: zarr.Group, name: str, source: str) -> Any:
    try:
        return root[name]
    except KeyError:
        raise InvalidArgument(f"{source}: no array {name!r}; the paper layout needs {list(PAPER_ARRAYS)}") from None


def import_paper_zarr(source: str | Path, out: str | Path, *, bgr: bool = False,
                      split: str = "imported") -> dict[str, Any]:
    """Convert episode by episode (memory holds one episode); returns a summary."""
    root = zarr.open_group(str(source), mode="r")
    arrays = {name: _open(root, name, str(source)) for name in PAPER_ARRAYS}
    ends = np.asarray(arrays["meta/episode_ends"][...], dtype=np.int64)
    n = arrays["data/action"].shape[0]
    if ends.ndim != 1 or (len(ends) and (ends[-1] != n or np.any(np.diff(np.concatenate([[0], ends])) <= 0))):
        raise InvalidArgument(f"{source}: meta/episode_ends must increase strictly and end at {n} steps, "
                              f"got {ends[:5].tolist()}...{ends[-1:].tolist()}")
    for name in PAPER_ARRAYS[:4]:
        if arrays[name].shape[0] != n:
            raise InvalidArgument(f"{source}: {name} has {arrays[name].shape[0]} steps, data/action has {n}")
    rgbm, wrist = arrays["data/rgbm"], arrays["data/right_cam_img"]
    if rgbm.ndim != 4 or rgbm.shape[-1] != 4:
        raise InvalidArgument(f"{source}: data/rgbm must be [N, H, W, 4] (RGB + mask), got {rgbm.shape}")
    if wrist.ndim != 4 or wrist.shape[-1] != 3:
        raise InvalidArgument(f"{source}: data/right_cam_img must be [N, H, W, 3], got {wrist.shape}")
    sizes = {"head": (rgbm.shape[2], rgbm.shape[1]), "wrist": (wrist.shape[2], wrist.shape[1])}
    order = slice(None, None, -1) if bgr else slice(None)
    collection = {"importer": "paper-zarr", "source": str(Path(source).resolve()), "bgr": bgr}
    with DatasetWriter(out, camera_sizes=sizes, collection=collection) as writer:
        start_at = len(writer.episodes)  # resumable: episodes already imported are skipped
        for i in range(start_at, len(ends)):
            lo, hi = (int(ends[i - 1]) if i else 0), int(ends[i])
            head = np.asarray(rgbm[lo:hi])
            writer.append(EpisodeData(
                head=head[..., :3][..., order], wrist=np.asarray(wrist[lo:hi])[..., order],
                state=np.asarray(arrays["data/right_state"][lo:hi]), action=np.asarray(arrays["data/action"][lo:hi]),
                mask=head[..., 3] != 0, scene={}, scene_id=f"imported-{i:06d}", split=split, target="target",
                extra={"source_episode": i}))
        return {"out": str(out), "episodes": len(writer.episodes), "new_episodes": len(writer.episodes) - start_at,
                "steps": n, "camera_sizes": sizes}
