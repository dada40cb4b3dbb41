"""Cutie (Cheng et al., 2024), the paper's mask tracker, when the user has installed it with its weights.

Cutie is not on PyPI: it installs from its repository (`pip install git+https://github.com/hkchengrex/Cutie`),
which is why it is imported lazily here and named in the error when it is missing. Its inference core takes a
normalised float image tensor [3, H, W] and, on the first frame, an index mask of the objects to track; later
frames only the image, and it answers per-object probabilities.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dexgrasp_client.errors import FailedPrecondition

INSTALL_HINT = ("the cutie tracker needs Cutie and its weights: pip install git+https://github.com/hkchengrex/Cutie "
                "and set DEXGRASP_PERCEPTION_CUTIE_WEIGHTS to its checkpoint (or use tracker=classical)")


class CutieTracker:
    name = "cutie"

    def __init__(self, weights: Path | str | None, *, device: str = "cpu") -> None:
        try:
            import torch
            from cutie.inference.inference_core import InferenceCore
            from cutie.utils.get_default_model import get_default_model
        except ImportError as exc:
            raise FailedPrecondition(f"{INSTALL_HINT} ({exc})") from None
        if weights is None or not Path(weights).is_file():
            raise FailedPrecondition(f"cutie_weights {weights}: not a file; {INSTALL_HINT}")
        self._torch = torch
        self._core = InferenceCore
        self.device = device
        self.network = get_default_model()
        self.network.load_weights(torch.load(weights, map_location=device, weights_only=True))
        self.network = self.network.to(device).eval()

    def start(self, image: np.ndarray, mask: np.ndarray) -> "CutieTrack":
        return CutieTrack(self, image, mask)


class CutieTrack:
    def __init__(self, tracker: CutieTracker, image: np.ndarray, mask: np.ndarray) -> None:
        self._tracker = tracker
        self._processor = tracker._core(tracker.network, cfg=tracker.network.cfg)
        torch = tracker._torch
        with torch.inference_mode():
            self._processor.step(self._tensor(image), torch.from_numpy(mask.astype(np.int64)).to(tracker.device),
                                 objects=[1])

    def _tensor(self, image: np.ndarray):
        torch = self._tracker._torch
        return torch.from_numpy(np.ascontiguousarray(image.transpose(2, 0, 1))).float().div(255).to(
            self._tracker.device)

    def step(self, image: np.ndarray, robot: np.ndarray | None = None) -> tuple[np.ndarray, float]:
        with self._tracker._torch.inference_mode():
            probabilities = self._processor.step(self._tensor(image))  # [1 + objects, H, W], background first
        object_probability = probabilities[1].cpu().numpy()
        mask = object_probability > 0.5
        return mask, float(object_probability[mask].mean()) if mask.any() else 0.0

    def close(self) -> None:
        self._processor.clear_memory()
