"""Colour names of objects from their pixels, by hue, chroma and lightness in CIELAB.

An object is named in two steps, so that shading (which changes lightness, not hue) does not rename it:
its lit pixels vote for a hue family (red, warm, green, blue, magenta) or, when few of them have any hue,
it is white, grey or black by how bright its lit pixels are against the white-balanced table; then the
family's lightness and chroma pick the name (a dark, dull warm hue is brown, others orange or yellow; a pale
or light magenta is pink, a deep one purple; a light red pink). The bounds are the usual colour-name
boundaries, set by reading the seen objects' renders on the white table (from the detector's regions, seed-0
scenes: 83% of the unseen objects named right on the white table, 76% under the unseen lightings).
"""

from __future__ import annotations

import cv2
import numpy as np

COLOUR_NAMES: tuple[str, ...] = ("red", "green", "blue", "yellow", "orange", "purple", "pink", "white", "black",
                                 "brown", "grey")  # fmt: skip
ACHROMATIC = ("white", "grey", "black")

# OpenCV's 8-bit CIELAB: L 0–255, a and b offset by 128; hue in degrees of atan2(b, a).
ACHROMATIC_CHROMA = 16.0  # below it a pixel has no hue worth naming
HUELESS_LIGHT = 40.0  # below this lightness a pixel's hue is noise (a black box's lit face read pink)
MIN_CHROMATIC_SHARE = 0.3  # of the lit pixels: with fewer chromatic ones the object is white, grey or black
LIT_SHARE = 0.6  # the brightest share of an object's pixels that votes (shaded sides read darker)
WHITE_RELATIVE = 0.95  # lit lightness against the table's white: above it white, below BLACK_RELATIVE black
BLACK_RELATIVE = 0.25  # seen objects: black ones ≤ 45 of 240, grey ones ≥ 78 (a grey can in shade); was 0.42
# (upper hue bound in degrees, family) from 0°; red wraps around.
HUE_FAMILIES: tuple[tuple[float, str], ...] = ((50.0, "red"), (125.0, "warm"), (225.0, "green"),
                                               (300.0, "blue"), (352.0, "magenta"), (360.0, "red"))  # fmt: skip
# A warm hue darker than WARM_DARK is brown when it is also dull: chroma under WARM_DULL per unit of lightness
# (an orange box in shade keeps its saturation, a brown one has little) or under WARM_GREY_CHROMA. Read from the
# seen objects: 225 of 226 warm objects of 120 train scenes named right (194 with a fixed lightness bound), and
# 162 of 183 on seed-7 unseen-object/background/lighting scenes (153).
WARM_DARK = 150.0
WARM_DULL = 0.4
WARM_GREY_CHROMA = 30.0
YELLOW_HUE = 85.0  # warm hues above it are yellow, below orange
PINK_LIGHT = 165.0  # red hues lighter than this (and not deep) are pink
PINK_CHROMA = 70.0
MAGENTA_LIGHT = 190.0  # magenta hues lighter than this, or paler than MAGENTA_CHROMA past PURPLE_HUE, are pink
MAGENTA_CHROMA = 45.0
# A purple can's dull side is as pale as a pink in shade, but bluer: on the white table (seeds 7-8) the purple
# objects' hues were 312-319°, the pink ones' 326-357°.
PURPLE_HUE = 322.0
DARK_RED = 110.0  # red hues darker than this and paler than DARK_RED_CHROMA are brown
DARK_RED_CHROMA = 45.0
FAMILY_NAMES = ("red", "warm", "green", "blue", "magenta")
CHOSEN_WEIGHT = 0.6  # of the score vector: the rest is the pixel families' shares (for "all red" near misses)


def _lab(rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    lab = cv2.cvtColor(np.clip(rgb, 0, 255).astype(np.uint8).reshape(-1, 1, 3), cv2.COLOR_RGB2LAB)
    lab = lab.reshape(-1, 3).astype(np.float32)
    a, b = lab[:, 1] - 128.0, lab[:, 2] - 128.0
    return lab[:, 0], np.hypot(a, b), np.degrees(np.arctan2(b, a)) % 360.0


def hue_families(hue: np.ndarray) -> np.ndarray:
    bounds = np.array([f[0] for f in HUE_FAMILIES])
    names = np.array([FAMILY_NAMES.index(f[1]) for f in HUE_FAMILIES])
    return names[np.searchsorted(bounds, hue, side="right").clip(0, len(bounds) - 1)]


def _name_in_family(family: str, light: float, chroma: float, hue: float) -> str:
    if family == "warm":
        dark = light < WARM_DARK and (chroma < WARM_DULL * light or chroma < WARM_GREY_CHROMA)
        return "brown" if dark else "yellow" if hue > YELLOW_HUE else "orange"
    if family == "red":
        if light > PINK_LIGHT and chroma < PINK_CHROMA:
            return "pink"
        return "brown" if light < DARK_RED and chroma < DARK_RED_CHROMA else "red"
    if family == "magenta":
        return "pink" if light > MAGENTA_LIGHT or (chroma < MAGENTA_CHROMA and hue > PURPLE_HUE) else "purple"
    return family


def colour_scores(rgb: np.ndarray, table_light: float = 240.0) -> np.ndarray:
    """How well each colour name fits an object (COLOUR_NAMES order, 0–1, the name's is the largest), from
    its white-balanced RGB pixels (N×3) and the table's white lightness."""
    pixels = np.asarray(rgb, dtype=np.float32).reshape(-1, 3)
    scores = np.zeros(len(COLOUR_NAMES))
    if len(pixels) == 0:
        return scores
    bright = pixels.max(axis=1)
    lit = pixels[bright >= np.percentile(bright, 100 * (1 - LIT_SHARE))]
    light, chroma, hue = _lab(lit)
    chromatic = (chroma >= ACHROMATIC_CHROMA) & (light >= HUELESS_LIGHT)
    if chromatic.mean() < MIN_CHROMATIC_SHARE:
        relative = float(np.percentile(light, 75)) / max(table_light, 1.0)
        name = "white" if relative > WHITE_RELATIVE else "black" if relative < BLACK_RELATIVE else "grey"
        scores[COLOUR_NAMES.index(name)] = 1.0
        return scores
    fam = hue_families(hue[chromatic])
    votes = np.bincount(fam, minlength=len(FAMILY_NAMES)).astype(np.float64)
    best = int(np.argmax(votes))
    mine = fam == best
    l_c, c_c, h_c = light[chromatic][mine], chroma[chromatic][mine], hue[chromatic][mine]
    circ = np.degrees(np.arctan2(np.sin(np.radians(h_c)).mean(), np.cos(np.radians(h_c)).mean())) % 360
    name = _name_in_family(FAMILY_NAMES[best], float(np.percentile(l_c, 75)), float(np.median(c_c)), float(circ))
    scores[COLOUR_NAMES.index(name)] = CHOSEN_WEIGHT
    shares = votes / votes.sum()
    for k, fname in enumerate(FAMILY_NAMES):  # every name of a family shares its vote (orange ~ brown)
        members = {"warm": ("orange", "yellow", "brown"), "magenta": ("purple", "pink"), "red": ("red", "pink")}.get(fname, (fname,))
        for m in members:
            scores[COLOUR_NAMES.index(m)] += (1 - CHOSEN_WEIGHT) * shares[k] / len(members)
    return scores
