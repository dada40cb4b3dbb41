"""What kind of thing a seen object is (bottle, can, box, ...), from its silhouette and surface in the head image.

A small softmax model on hand-made features of the detected region (elongation, fill, roundness, convexity,
size against its place in the image — far objects look smaller), fitted
offline on detections of the *seen* objects only (`python -m services.planner.fit_categories`, which writes
`data/categories.json`), so unseen objects are classified zero-shot. Each category also carries the words that
describe its seen members (their names and attributes), which the language side compares with a prompt's noun
by sentence embedding ("drinks" → bottle, can, juice box; "snack" → snack bag).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

MODEL_PATH = Path(__file__).with_name("data") / "categories.json"
# Silhouette and place only: dark/bright shares, lightness spread and edge density were tried and dropped, since
# the unseen lightings change them (zero-shot category accuracy there 37% with them, 41% without; 53% vs 48% on
# the white table, but grounding under the lightings fell 4 points with them). Seven surface statistics (colour
# spreads, a second colour, the top against the middle) were tried again: sharper on seen objects, surer where
# wrong on unseen ones, completion 88.5 → 85.0 % (docs/planner.md).
# The profile features (top/bottom row width against the widest row, its spread, the fitted ellipse's overlap,
# the deepest notch) tell a bottle's neck, a cup's handle and a ball's outline: on the same detections they
# added 2-3 points zero-shot (unseen objects 53 → 55%, unseen lightings 41 → 44%); with this round's detector,
# 57% and 46% (docs/planner.md).
# The outline's corners (a polygon fitted within 2 % of the perimeter), the share of it on long straight edges and
# two Hu moments tell a box's straight-sided outline from a cylinder's and a ball's: zero-shot accuracy on the
# unseen objects' detections 56 → 65 %, boxes found 34 → 66 % (at p ≥ 0.4), balls 68 → 85 % (docs/planner.md).
# The outline's height in the image (log of its share of the image height): with `y` and `log_area` it says how
# tall the object stands, which the area alone blurs with its width — only a tall cylinder is surely a jar, a tall
# box a juice box. Refitted with it (2026-12-25), zero-shot accuracy on the unseen objects' detections (60 scenes)
# seed 7 0.721 → 0.744, seed 0 0.746 → 0.764 (0.736 / 0.752 from the refit alone) (docs/planner.md).
# The lit faces (the pixels near the object's own brightest, so a light's brightness or colour cancels): how much
# of the object they cover, how high in it they lie and how much of its upper band they fill. Light from above
# makes a closed top bright and the sides darker; a cup's open top shows its inner wall instead, a box its lid, a
# ball a small highlight — what the silhouette cannot tell (a cup from a yogurt, a jar from a can). On the same
# detections, held-out seen instances 0.49 → 0.67, zero-shot unseen objects 0.54 → 0.68, unseen lightings 0.50
# unchanged but with a lower log-loss (1.93 → 1.78; docs/planner.md).
SILHOUETTE_FEATURES = ("aspect", "fill", "circularity", "solidity", "height_over_width", "log_area", "y", "x",
                       "top_width", "bottom_width", "width_spread", "ellipse_overlap", "notch_depth",
                       "corners", "straight_share", "hu2", "hu3", "log_height")  # fmt: skip
BODY_FEATURES = tuple(f"body_{name}" for name in SILHOUETTE_FEATURES)
FEATURE_NAMES = SILHOUETTE_FEATURES + ("lit_share", "lit_height", "lit_top_band") + BODY_FEATURES
# The model averages a softmax on the silhouette of the object's body alone with one on the whole object's
# silhouette and lit faces. The body is what differs clearly from the table, without a faint lid the detector adds
# (`scene_vision._with_lids`): a can's white lid makes it one more lidded cylinder, its body alone keeps the
# outline the seen cans have. With the whole silhouette as the first view instead, zero-shot on unseen objects
# (seeds 0 / 1 / 7) was 0.68 / 0.72 / 0.71 and "all drinks" fell 83 → 68 % of proposals; with the body 0.71 /
# 0.73 / 0.69, unseen lightings 0.59 (docs/planner.md).
VIEWS = (BODY_FEATURES, SILHOUETTE_FEATURES + ("lit_share", "lit_height", "lit_top_band"))
CORNER_TOLERANCE = 0.02  # of the perimeter: the fitted polygon's largest distance from the outline
STRAIGHT_EDGE = 0.3  # an edge of the fitted polygon counts as straight when longer than this × √area
LIT_LEVEL = 0.85  # of the object's bright lightness (its 95th percentile): a pixel at least this bright is lit
TOP_BAND = 0.3  # of the object's height: its upper band


def _lit_faces(mask: np.ndarray, rgb: np.ndarray) -> tuple[float, float, float]:
    """(share of the object lit, the lit pixels' mean height in it 0 top … 1 bottom, share of its upper band lit)
    of a region `mask` of the RGB image `rgb` (same size). Its rim is left out: it mixes with the table."""
    inner = cv2.erode(mask.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
    if inner.sum() < 8:
        inner = mask
    light = cv2.cvtColor(np.clip(rgb, 0, 255).astype(np.uint8), cv2.COLOR_RGB2LAB)[..., 0].astype(np.float32)
    lit = (light >= LIT_LEVEL * (np.percentile(light[inner], 95) + 1.0)) & inner
    ys = np.nonzero(inner)[0]
    top, height = ys.min(), np.ptp(ys) + 1
    lit_rows = np.nonzero(lit)[0]
    band = inner.copy()
    band[top + int(TOP_BAND * height):] = False
    return (float(lit.sum()) / float(inner.sum()),
            float((lit_rows.mean() - top) / height) if len(lit_rows) else 0.5,
            float((lit & band).sum()) / max(float(band.sum()), 1.0))


def region_features(mask: np.ndarray, rgb: np.ndarray, body: np.ndarray | None = None) -> np.ndarray:
    """FEATURE_NAMES of one region: `mask` bool at the detection scale, `rgb` the (white-balanced) image it was
    found in, at the same scale, `body` the part of the mask that differs clearly from the table (default: all)."""
    whole = _region_features(mask, rgb)
    own = whole if body is None or body is mask else _region_features(body, rgb)
    return np.concatenate([whole, own[:len(SILHOUETTE_FEATURES)]])


def _region_features(mask: np.ndarray, rgb: np.ndarray) -> np.ndarray:
    m = mask.astype(np.uint8)
    contours, _ = cv2.findContours(m, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    contour = max(contours, key=cv2.contourArea)
    area = max(float(m.sum()), 1.0)
    (_, _), (rw, rh), _ = cv2.minAreaRect(contour)
    long_side, short_side = max(rw, rh, 1.0), max(min(rw, rh), 1.0)
    perimeter = cv2.arcLength(contour, True)
    hull = max(cv2.contourArea(cv2.convexHull(contour)), 1.0)
    x, y, w, h = cv2.boundingRect(contour)
    height, width = rgb.shape[:2]
    rows = m[y:y + h].sum(axis=1).astype(np.float64)
    widest = max(rows.max(), 1.0)
    band = max(1, h // 5)
    ellipse = np.zeros_like(m)
    if len(contour) >= 5:
        (cx, cy), axes, angle = cv2.fitEllipse(contour)
        if np.isfinite([cx, cy, *axes, angle]).all() and max(axes) < 4 * max(w, h):  # a line fits no ellipse
            cv2.ellipse(ellipse, ((cx, cy), axes, angle), 1, -1)
    overlap = float((ellipse & m).sum()) / max(float((ellipse | m).sum()), 1.0)
    notch = 0.0
    if len(contour) >= 4:
        try:
            defects = cv2.convexityDefects(contour, cv2.convexHull(contour, returnPoints=False))
        except cv2.error:  # a self-touching contour has no well-defined hull order
            defects = None
        if defects is not None and len(defects):
            notch = float(np.asarray(defects).reshape(-1, 4)[:, 3].max()) / 256.0 / np.sqrt(area)
    polygon = cv2.approxPolyDP(contour, CORNER_TOLERANCE * perimeter, True).reshape(-1, 2).astype(np.float64)
    edges = np.linalg.norm(np.roll(polygon, -1, axis=0) - polygon, axis=1)
    hu = cv2.HuMoments(cv2.moments(m)).ravel()
    hu = -np.sign(hu) * np.log10(np.abs(hu) + 1e-12)  # the moments span decades: compare their magnitudes
    wx, wy, ww, wh = cv2.boundingRect(m)  # the whole region and a pixel of table around it, so its rim erodes
    window = np.s_[max(wy - 1, 0):wy + wh + 1, max(wx - 1, 0):wx + ww + 1]  # as in the image
    return np.array([
        long_side / short_side,
        area / max(rw * rh, 1.0),
        4 * np.pi * area / max(perimeter ** 2, 1.0),
        area / hull,
        h / max(w, 1),
        np.log(area / (width * height)),
        (y + h / 2) / height,
        (x + w / 2) / width,
        np.median(rows[:band]) / widest,
        np.median(rows[-band:]) / widest,
        rows.std() / widest,
        overlap,
        notch,
        len(polygon),
        edges[edges > STRAIGHT_EDGE * np.sqrt(area)].sum() / max(perimeter, 1.0),
        hu[1],
        hu[2],
        np.log(h / height),
        *_lit_faces(mask[window], rgb[window]),
    ], dtype=np.float64)  # fmt: skip


@dataclass(frozen=True)
class Softmax:
    """One multinomial logistic regression over some of the FEATURE_NAMES columns."""

    columns: tuple[int, ...]  # indices into FEATURE_NAMES
    mean: np.ndarray
    scale: np.ndarray
    weights: np.ndarray  # (columns + 1) × categories

    def probabilities(self, features: np.ndarray) -> np.ndarray:
        z = (np.atleast_2d(features)[:, list(self.columns)] - self.mean) / self.scale
        logits = np.hstack([z, np.ones((len(z), 1))]) @ self.weights
        logits -= logits.max(axis=1, keepdims=True)
        p = np.exp(logits)
        return p / p.sum(axis=1, keepdims=True)

    @classmethod
    def fit(cls, columns: tuple[int, ...], x: np.ndarray, y: np.ndarray, classes: int) -> "Softmax":
        return cls(columns, *fit_softmax(x[:, list(columns)], y, classes))


@dataclass(frozen=True)
class CategoryModel:
    categories: tuple[str, ...]
    members: dict[str, list[str]]  # category → the words describing each seen member ("box, drink, food, tea box")
    views: tuple[Softmax, ...]  # averaged (VIEWS)
    accuracy: dict[str, float]  # as fitted: train and held-out seen scenes

    @property
    def words(self) -> dict[str, str]:
        """category → all the words describing its seen members."""
        return {c: ", ".join(sorted({w.strip() for m in ms for w in m.split(",")})) for c, ms in self.members.items()}

    def probabilities(self, features: np.ndarray) -> np.ndarray:
        return np.mean([view.probabilities(features) for view in self.views], axis=0)

    def to_json(self) -> str:
        views = [{"features": [FEATURE_NAMES[c] for c in v.columns], "mean": v.mean.round(6).tolist(),
                  "scale": v.scale.round(6).tolist(), "weights": v.weights.round(5).tolist()} for v in self.views]
        return json.dumps({"format": "dexgrasp-planner-categories/2", "features": list(FEATURE_NAMES),
                           "categories": list(self.categories), "members": self.members, "views": views,
                           "accuracy": self.accuracy}, indent=1)

    @classmethod
    def load(cls, path: str | Path = MODEL_PATH) -> "CategoryModel":
        data = json.loads(Path(path).read_text())
        if data.get("features") != list(FEATURE_NAMES) or "views" not in data:
            raise ValueError(f"{path}: features {data.get('features')} differ from {list(FEATURE_NAMES)} or it has "
                             "no views (an older format); refit it with python -m services.planner.fit_categories")
        views = tuple(Softmax(tuple(FEATURE_NAMES.index(f) for f in v["features"]), np.array(v["mean"]),
                              np.array(v["scale"]), np.array(v["weights"])) for v in data["views"])
        return cls(tuple(data["categories"]), data["members"], views, data.get("accuracy", {}))


def fit_softmax(x: np.ndarray, y: np.ndarray, classes: int, l2: float = 1e-2, steps: int = 3000,
                rate: float = 0.5) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Multinomial logistic regression by gradient descent on standardised features: (mean, scale, weights)."""
    mean, scale = x.mean(axis=0), x.std(axis=0) + 1e-6
    z = np.hstack([(x - mean) / scale, np.ones((len(x), 1))])
    onehot = np.eye(classes)[y]
    w = np.zeros((z.shape[1], classes))
    for _ in range(steps):
        logits = z @ w
        logits -= logits.max(axis=1, keepdims=True)
        p = np.exp(logits)
        p /= p.sum(axis=1, keepdims=True)
        grad = z.T @ (p - onehot) / len(z) + l2 * np.vstack([w[:-1], np.zeros((1, classes))])
        w -= rate * grad
    return mean, scale, w
