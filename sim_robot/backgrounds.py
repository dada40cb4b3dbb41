"""Table-top backgrounds: the paper's white training table and its six unseen table covers.

Each background is a procedural RGB image painted in world coordinates (metres) and laid once over the top face
of the `table_top` box, so a pad or board sits under the object workspace with the white table around it, as in
the paper's photos. Images are generated (seeded, deterministic), so nothing binary lives in the repository.
"""

from __future__ import annotations

import zlib
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache

import mujoco
import numpy as np

from sim_robot.scene_errors import SceneError, unknown_name

TABLE_GEOM = "table_top"
PX_PER_M = 400.0  # 2.5 mm per texel: fine enough for 3 cm calibration squares seen from the head camera

# Painter: (X, Y, rng) -> H×W×3 float RGB in [0, 1]; X, Y are the world coordinates of each texel [m].
Painter = Callable[[np.ndarray, np.ndarray, np.random.Generator], np.ndarray]

_WHITE = np.array([0.93, 0.93, 0.91])


@dataclass(frozen=True)
class Background:
    name: str
    description: str
    seen: bool  # True only for the training background
    paint: Painter


def _rgb(shape: tuple[int, int], colour) -> np.ndarray:
    return np.broadcast_to(np.asarray(colour, dtype=np.float64), (*shape, 3)).copy()


def _noise(rng: np.random.Generator, shape: tuple[int, int], sigma: float) -> np.ndarray:
    return rng.normal(0.0, sigma, (*shape, 1))


def _rounded_rect(X, Y, x0: float, x1: float, y0: float, y1: float, radius: float) -> np.ndarray:
    """Boolean mask of a rectangle with rounded corners, in world coordinates."""
    dx = np.maximum(np.maximum(x0 + radius - X, X - (x1 - radius)), 0.0)
    dy = np.maximum(np.maximum(y0 + radius - Y, Y - (y1 - radius)), 0.0)
    return (dx**2 + dy**2 <= radius**2) & (X >= x0) & (X <= x1) & (Y >= y0) & (Y <= y1)


def _white_table(X, Y, rng):
    return _rgb(X.shape, _WHITE) + _noise(rng, X.shape, 0.01)


def _on_table(cover: np.ndarray, mask: np.ndarray, X, rng) -> np.ndarray:
    """Lay a cover (a pad, a towel, a board) on the white table where `mask` is set."""
    out = _white_table(X, None, rng)
    out[mask] = cover[mask]
    return out


# The covers span a little more than the object workspace (x 0.35-0.65, y -0.25-0.25) so no object overhangs.
_PAD = dict(x0=0.27, x1=0.73, y0=-0.34, y1=0.34)


def _black_mouse_pad(X, Y, rng):
    mask = _rounded_rect(X, Y, **_PAD, radius=0.03)
    inner = _rounded_rect(X, Y, _PAD["x0"] + 0.004, _PAD["x1"] - 0.004, _PAD["y0"] + 0.004, _PAD["y1"] - 0.004, 0.026)
    cover = _rgb(X.shape, (0.06, 0.06, 0.07)) + _noise(rng, X.shape, 0.012)
    cover[mask & ~inner] = (0.28, 0.28, 0.3)  # stitched rim, as on a real pad
    return _on_table(cover, mask, X, rng)


def _pink_towel(X, Y, rng):
    mask = _rounded_rect(X, Y, 0.25, 0.75, -0.36, 0.36, radius=0.01)
    weave = 0.05 * np.sin(2 * np.pi * X / 0.004)[..., None] * np.sin(2 * np.pi * Y / 0.004)[..., None]
    cover = _rgb(X.shape, (0.96, 0.58, 0.70)) + weave + _noise(rng, X.shape, 0.04)
    for xc in (0.29, 0.71):  # woven bands near the towel's ends
        cover[np.abs(X - xc) < 0.012] = (0.98, 0.93, 0.95)
    return _on_table(cover, mask, X, rng)


def _colourful_tablecloth(X, Y, rng):
    palette = np.array(
        [(0.9, 0.15, 0.15), (0.98, 0.82, 0.1), (0.1, 0.35, 0.85), (0.15, 0.7, 0.3), (0.98, 0.5, 0.05), (0.6, 0.2, 0.7)]
    )
    cell = 0.05
    i = np.floor(X / cell).astype(int)
    j = np.floor(Y / cell).astype(int)
    out = palette[(i + 2 * j) % len(palette)]
    # White flowers in every other cell: the busy pattern is the point (background distraction).
    cx = (i + 0.5) * cell
    cy = (j + 0.5) * cell
    petals = ((X - cx) ** 2 + (Y - cy) ** 2 < 0.012**2) & ((i + j) % 2 == 0)
    out[petals] = (0.97, 0.97, 0.95)
    out[((X - cx) ** 2 + (Y - cy) ** 2 < 0.004**2) & ((i + j) % 2 == 0)] = (0.98, 0.8, 0.1)
    return out + _noise(rng, X.shape, 0.015)


def _black_white_pad(X, Y, rng):
    mask = _rounded_rect(X, Y, **_PAD, radius=0.03)
    phase = (X + 0.02 * np.sin(2 * np.pi * Y / 0.12) + 0.01 * np.sin(2 * np.pi * Y / 0.05)) / 0.035
    stripes = np.sin(2 * np.pi * phase) > 0
    cover = np.where(stripes[..., None], 0.95, 0.05) * np.ones(3)
    return _on_table(cover + _noise(rng, X.shape, 0.01), mask, X, rng)


def _wooden_board(X, Y, rng):
    mask = _rounded_rect(X, Y, **_PAD, radius=0.005)
    t = X / 0.011 + 0.9 * np.sin(Y * 9.0 + X * 3.0) + 0.3 * np.sin(Y * 31.0)
    grain = (0.5 + 0.5 * np.sin(2 * np.pi * t))[..., None] ** 2
    light, dark = np.array([0.74, 0.54, 0.33]), np.array([0.50, 0.31, 0.16])
    cover = light * (1 - grain) + dark * grain + _noise(rng, X.shape, 0.02)
    seam = np.abs(((X - _PAD["x0"]) % 0.115) - 0.0575) > 0.056  # planks 11.5 cm wide
    cover[seam] = (0.3, 0.18, 0.08)
    return _on_table(cover, mask, X, rng)


def _calibration_board(X, Y, rng):
    mask = _rounded_rect(X, Y, 0.26, 0.74, -0.35, 0.35, radius=0.002)
    square = 0.03
    border = 0.02
    inside = (X > 0.26 + border) & (X < 0.74 - border) & (Y > -0.35 + border) & (Y < 0.35 - border)
    checker = (np.floor((X - 0.26 - border) / square) + np.floor((Y + 0.35 - border) / square)) % 2 == 0
    cover = _rgb(X.shape, (0.97, 0.97, 0.97))
    cover[inside & checker] = (0.04, 0.04, 0.04)
    return _on_table(cover + _noise(rng, X.shape, 0.005), mask, X, rng)


BACKGROUNDS: dict[str, Background] = {
    b.name: b
    for b in (
        Background("white_table", "plain white table (the training background)", True, _white_table),
        Background("black_mouse_pad", "large black desk mouse pad under the workspace", False, _black_mouse_pad),
        Background("pink_towel", "pink terry towel with white bands", False, _pink_towel),
        Background("colourful_tablecloth", "busy multi-coloured tablecloth with flowers", False, _colourful_tablecloth),
        Background("black_white_pad", "black-and-white zebra-striped mouse pad", False, _black_white_pad),
        Background("wooden_board", "wooden board of grained planks", False, _wooden_board),
        Background("calibration_board", "black-and-white checkerboard (3 cm squares)", False, _calibration_board),
    )
}
BACKGROUND_NAMES: tuple[str, ...] = tuple(BACKGROUNDS)
TRAIN_BACKGROUND = "white_table"
UNSEEN_BACKGROUNDS: tuple[str, ...] = tuple(n for n, b in BACKGROUNDS.items() if not b.seen)


def get_background(name: str) -> Background:
    try:
        return BACKGROUNDS[name]
    except KeyError:
        raise unknown_name("background", name, BACKGROUND_NAMES) from None


@lru_cache(maxsize=16)
def background_image(name: str, x_range: tuple[float, float], y_range: tuple[float, float]) -> np.ndarray:
    """The background painted over a table top spanning x_range × y_range [m], as uint8 RGB.

    Texel layout matches how MuJoCo lays a 2D texture on a box's +z face: columns run along +x, rows along −y
    (row 0 is the table's +y edge). Read-only because it is cached.
    """
    bg = get_background(name)
    width = max(2, round((x_range[1] - x_range[0]) * PX_PER_M))
    height = max(2, round((y_range[1] - y_range[0]) * PX_PER_M))
    xs = x_range[0] + (np.arange(width) + 0.5) / width * (x_range[1] - x_range[0])
    ys = y_range[1] - (np.arange(height) + 0.5) / height * (y_range[1] - y_range[0])
    X, Y = np.meshgrid(xs, ys)
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    img = (np.clip(bg.paint(X, Y, rng), 0.0, 1.0) * 255).round().astype(np.uint8)
    img.setflags(write=False)
    return img


def apply_background(spec: mujoco.MjSpec, name: str, geom_name: str = TABLE_GEOM) -> None:
    """Give the table-top box geom a material painted with background `name`."""
    get_background(name)  # fail on a bad name before touching the spec
    geom = spec.geom(geom_name)
    if geom is None:
        raise SceneError(f"cannot apply background {name!r}: the spec has no geom named {geom_name!r}")
    if geom.type != mujoco.mjtGeom.mjGEOM_BOX:
        raise SceneError(f"geom {geom_name!r} must be a box to carry a background, got {geom.type}")
    if not np.allclose(geom.quat, [1, 0, 0, 0]):
        raise SceneError(f"geom {geom_name!r} must be axis-aligned to carry a background")
    # Paint in world coordinates; the table geom sits on the world body, so geom.pos is its world position.
    cx, cy = float(geom.pos[0]), float(geom.pos[1])
    hx, hy = float(geom.size[0]), float(geom.size[1])
    img = background_image(name, (cx - hx, cx + hx), (cy - hy, cy + hy))
    tex_name, mat_name = f"background/{name}", f"background/{name}"
    if spec.texture(tex_name) is None:
        tex = spec.add_texture(
            name=tex_name, type=mujoco.mjtTexture.mjTEXTURE_2D, width=img.shape[1], height=img.shape[0], nchannel=3
        )
        tex.data = img.tobytes()
        mat = spec.add_material(name=mat_name, texrepeat=[1, 1], texuniform=False, specular=0.1, shininess=0.1)
        textures = list(mat.textures)
        textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = tex_name
        mat.textures = textures
    geom.material = mat_name
