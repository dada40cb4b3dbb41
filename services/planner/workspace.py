"""The paper's workspace crop: everything outside the table region of the head image painted white.

Proposal, grounding and completion only need what is on the table, so the planner's images for them show
the workspace alone (Appendix A); verification sees the full images (the lifted hand may be outside).
"""

from __future__ import annotations

import numpy as np

# Fractions (x1, y1, x2, y2) of the head image that hold every generated scene's objects on the emulator's
# head camera (measured over 30 train scenes: objects span x 0.24–0.77, y 0.16–0.77), with a margin.
DEFAULT_WORKSPACE: tuple[float, float, float, float] = (0.18, 0.08, 0.82, 0.84)
WHITE = 255


def region_pixels(workspace: tuple[float, float, float, float], width: int, height: int) -> tuple[int, int, int, int]:
    """The workspace as integer pixel bounds (x1, y1, x2, y2), x2/y2 exclusive."""
    x1, y1, x2, y2 = workspace
    return (int(round(x1 * width)), int(round(y1 * height)), int(round(x2 * width)), int(round(y2 * height)))


def region_mask(workspace: tuple[float, float, float, float], width: int, height: int) -> np.ndarray:
    x1, y1, x2, y2 = region_pixels(workspace, width, height)
    mask = np.zeros((height, width), dtype=bool)
    mask[y1:y2, x1:x2] = True
    return mask


def crop_to_workspace(image: np.ndarray, workspace: tuple[float, float, float, float]) -> np.ndarray:
    """A copy of the RGB image, same size, white outside the workspace (so boxes keep their coordinates)."""
    h, w = image.shape[:2]
    x1, y1, x2, y2 = region_pixels(workspace, w, h)
    out = np.full_like(image, WHITE)
    out[y1:y2, x1:x2] = image[y1:y2, x1:x2]
    return out
