"""The offline tracker: an object at rest is what still shows of its rest silhouette; a moving one is its last
mask moved by the measured shift and re-cut by GrabCut; a lost one is searched for by its colours.

The scene is static except for the arm, the hand and what they move, so the frame at which the object was last
seen at rest (the first frame, or the frame it settled in after a push) is a background model: under a steady
light every pixel that still shows what it showed then is unchanged scenery — or, inside the rest silhouette,
the object itself, visible (a pixel shows what it showed when it is within a level of it, or within a share of
its brightness where that is less: a black ball over a black pad differs by a few levels, a change there).
Each frame:
1. measure the object's shift by masked template matching of its last mask against the new frame (a lift is
   followed from its first frame); while at rest, the shift counts only when more of the object matches it than
   still shows where it rested (a grey arm sweeping over a grey can matches some shift, the can's rest pixels
   more), and once it counts the object is moving;
2. at rest under a steady light, the mask is the rest silhouette's unchanged pixels — no cut, none of the hand
   taken however alike its colours; when they are gone the object is hidden (an empty mask), unless what was left
   of it moved (lifted): then it is followed;
3. moving, or under a changing light (disco: most of the view changes every frame and there is no "unchanged"),
   the last mask is shifted and re-cut by GrabCut in a band around it — the shifted mask "probably object", the
   band "probably background", unchanged scenery, pixels outside the rest silhouette of an object at rest,
   pixels the colour model gives to the background and pixels of the prediction that changed since the last frame
   (an occluder arriving) "background";
4. hidden or lost, a window growing every frame is searched for a region of the object's colours that came in
   since the rest frame, and re-cut (re-detection after a push, an occlusion, or a lift out of sight); a moving
   object still for a few frames and seen well becomes at rest there, and one whose track stayed at its rest
   place while its rest silhouette shows again as it did (an arm swept over it) is at rest again; under a
   changing light, one lost where it rested whose outline still shows there is held there.
The colour model's background learns the ring around the object and, under a steady light, a second model learns
what came in (the arm and hand): the object is judged against that one, so a white lid is not "table".
Confidence is the mean colour posterior inside the mask times the visible fraction of the first-frame area.
Frames are scaled by one exposure gain fixed at the first frame, so dim scenes keep the contrast these tests need.
Told where the robot is seen, the tracker never takes those pixels for the object at rest or re-detects it there,
may re-detect a moving object (carried in the hand) — down to the sliver of it that shows beside the fingers,
which GrabCut would wipe out — searches beside them at a lower bar (an object coming into view in the hand shows
there first, in colours the arm's model barely tells from it), and leaves them out of its answer (the track keeps
its whole estimate, the part behind the fingers included).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .colour_model import ColourModel, colour_bins
from .grabcut import BACKGROUND, FOREGROUND, PROBABLY_BACKGROUND, PROBABLY_FOREGROUND, cut_labels
from .masks import clean, disk, mask_box


@dataclass(frozen=True)
class TrackerTuning:
    ring_px: int = 14  # width of the band around the mask the background model learns from
    band_scale: float = 0.35  # how far the object may move or grow in a frame, in object sizes...
    band_min_px: int = 10  # ...and in pixels at least
    iterations: int = 2
    veto_posterior: float = 0.15  # colour this unlikely to be the object is background for GrabCut
    min_visible_fraction: float = 0.02  # of the first-frame area, below which a found object counts as hidden...
    min_visible_px: int = 12  # ...and pixels; a followed one is followed down to this sliver (in the closed hand)
    search_scale: float = 1.0  # re-detection margin around the prediction, in object sizes...
    search_growth_px: int = 12  # ...plus this per frame unseen
    found_posterior: float = 0.6  # a re-detected region must be at least this likely to be the object
    foreground_rate: float = 0.05
    background_rate: float = 0.25
    confident: float = 0.5  # above this, the frame updates the foreground model and the velocity
    max_growth: float = 2.0  # a mask larger than this times the first-frame area has leaked
    changed_level: int = 40  # a pixel of the prediction whose colour changed by more is an occluder arriving
    moved_fraction: float = 0.4  # ...unless more of the prediction than this changed: then the object moved
    motion_scale: float = 0.5  # the measured shift per frame reaches this many object sizes...
    motion_min_px: int = 12  # ...and this many pixels at least, around the constant-velocity prediction
    min_match_px: int = 40  # a mask smaller than this is too little to measure its motion: predict instead
    follow_band_scale: float = 0.1  # while followed, the mask may change only this close to its last shape...
    follow_band_px: int = 4  # ...in pixels at least (a wide band lets a cut creep onto the hand frame by frame)
    regrow_fraction: float = 0.3  # ...unless it holds less than this of the first-frame area
    rest_level: int = 12  # a pixel within this of the rest frame shows what it showed then...
    change_relative: float = 0.25  # ...or within this share of its brightness where that is less (also for the
    change_least: int = 4  # motion's match under a steady light), but never less than this: dark is not noisy
    settle_frames: int = 3  # a moved object still for this many frames, with this much of its first-frame...
    settle_fraction: float = 0.4  # ...area seen, becomes the new rest reference
    rest_margin_px: int = 2  # an object at rest stays inside its rest silhouette grown by this
    steady_light_fraction: float = 0.7  # the light is steady while this much of the view is as in the rest frame
    speck_px: int = 4  # visible pieces of an object at rest smaller than this are noise
    back_inside_fraction: float = 0.8  # a track this much inside its rest silhouette, whose silhouette...
    back_visible_fraction: float = 0.6  # ...shows this much as it did at rest, is at rest again
    moved_away_fraction: float = 0.05  # a hidden object at rest is re-found elsewhere only this much of it at once
    held_outline: float = 0.6  # under a changing light, a lost object whose outline correlates this well with...
    # ...its rest frame's is still where it rested
    hand_contact_px: int = 3  # a region of the object's colours this near the robot's pixels, and holding...
    sliver_fraction: float = 0.25  # ...at most this of the first-frame area, is what shows of it in the hand...
    sliver_posterior: float = 0.75  # ...when its colours are surely the object's (a shared colour is scenery)
    carried_posterior: float = 0.5  # this near the robot, colours more the object's than the arm's may be it
    arrivals_confidence: float = 0.4  # frames less sure than this teach the arrivals model nothing
    exposure_white: float = 235.0  # frames are scaled so that the first frame's brightest part reaches this...
    max_gain: float = 6.0  # ...by at most this factor


class ClassicalTrack:
    """One tracked object; not thread-safe (the session store serialises calls per session)."""

    def __init__(self, image: np.ndarray, mask: np.ndarray, tuning: TrackerTuning = TrackerTuning()) -> None:
        self.tuning = tuning
        # In dim light every colour lies in the lowest few levels: a dark hand over a dark cup then differs by
        # less than the rest test's level and shares its colour bins. One gain for the whole track, from the
        # first frame, restores the contrast and keeps frames comparable with each other.
        bright = float(np.percentile(cv2.cvtColor(image[::4, ::4], cv2.COLOR_RGB2GRAY), 99))
        self.gain = float(np.clip(tuning.exposure_white / max(bright, 1.0), 1.0, tuning.max_gain))
        image = self._exposed(image)
        self.size = (image.shape[1], image.shape[0])
        self.model = ColourModel(colour_bins(image), mask, self._ring(mask))
        self.reference_area = max(int(np.count_nonzero(mask)), 1)
        box = mask_box(mask)
        self.extent = np.array([box[2] - box[0], box[3] - box[1]]) if box is not None else np.array([20.0, 20.0])
        self.centre = _centroid(mask) if box is not None else np.array(self.size, dtype=np.float64) / 2
        self.mask = mask.copy()
        self.previous = image
        self.velocity = np.zeros(2)
        self.unseen = 0 if box is not None else 1
        self.steady_light = False
        self._robot: np.ndarray | None = None
        self._rest(image, mask)

    def _rest(self, image: np.ndarray, mask: np.ndarray) -> None:
        """Take this frame as the rest reference: the object at rest here, the scene around it as it is."""
        self.rest_image, self.rest_mask = image, mask.copy()
        self.resting = True  # not seen moving since the rest frame
        self.still = 0

    def _ring(self, mask: np.ndarray) -> np.ndarray:
        grown = cv2.dilate(mask.astype(np.uint8), disk(self.tuning.ring_px)) > 0
        return grown & ~mask

    def _around(self, centre: np.ndarray, margin: float) -> tuple[int, int, int, int]:
        w, h = self.size
        half = self.extent / 2 + margin
        x1, y1 = int(max(0, centre[0] - half[0])), int(max(0, centre[1] - half[1]))
        x2, y2 = int(min(w, centre[0] + half[0] + 1)), int(min(h, centre[1] + half[1] + 1))
        if x2 - x1 < 4 or y2 - y1 < 4:  # the prediction left the image: search all of it
            return 0, 0, w, h
        return x1, y1, x2, y2

    def close(self) -> None:
        self.previous = None

    def _exposed(self, image: np.ndarray) -> np.ndarray:
        return image if self.gain == 1.0 else cv2.convertScaleAbs(image, alpha=self.gain)

    def step(self, image: np.ndarray, robot: np.ndarray | None = None) -> tuple[np.ndarray, float]:
        """The object's mask in this frame and the confidence in it. `robot` (optional, bool HxW): where the
        robot's own arm and hand are seen, which the object's visible pixels never are."""
        t = self.tuning
        image = self._exposed(image)
        self._robot = robot
        band = max(t.band_min_px, t.band_scale * float(self.extent.max()))
        follow = max(t.follow_band_px, t.follow_band_scale * float(self.extent.max()))
        found, motion = None, None
        previous, self.previous = self.previous, image
        unchanged = self._unchanged_since_rest(image)
        steady_light = self.steady_light = unchanged is not None
        if unchanged is None:
            unchanged = np.zeros(image.shape[:2], dtype=bool)
        scenery = unchanged & ~self.rest_mask
        if not self.resting and steady_light and self._back_at_rest(image, unchanged):
            self.resting, self.still = True, 0
        if self.unseen == 0:
            motion = self._measure_motion(previous, image)
            if self.resting:
                # At rest, the object has moved only when more of it matches the shift than still shows where
                # it rested: a grey arm sweeping over a grey can matches some shift, the can's rest pixels more.
                resting = int(np.count_nonzero(unchanged & self.rest_mask))
                if resting >= self._matching(previous, image, motion):
                    motion = np.zeros(2)
                self.resting = not motion.any()
        if self.resting and steady_light:
            # Under a steady light an object at rest is exactly the part of its rest silhouette that still shows
            # what it showed: no cut needed, none of the hand taken. (A pixel that only darkened may be in the
            # hand's shadow, or under a grey finger over a grey can: the two cannot be told apart by colour, and
            # counting it hidden costs less.)
            found = self._still_visible(image, unchanged)
            if found is None and self.unseen == 0 and motion.any():  # lifted: what is left of it moved
                found = self._recut(image, _shift(self.mask, motion), band, previous, motion,
                                    sure_background=scenery)
                self.resting = found is None
            elif found is None and self.unseen > 0 and previous is not None:
                # Hidden where it rested, moved away at once (a push), or lifted in the hand out of sight: a
                # region of its colours (against the arm's) that came in since is it.
                found = self._redetect(image, band, scenery, None, least=t.moved_away_fraction * self.reference_area)
                if found is not None:
                    self.resting = False
        elif self.unseen == 0:
            # Under a changing light (no rest cues) the cut may move further per frame: the object's colours
            # change under it; under a steady light unchanged scenery bounds it and a narrow band suffices.
            # A track followed down to a small part of the object may grow back as the object turns into view.
            part = np.count_nonzero(self.mask) < t.regrow_fraction * self.reference_area
            found = self._recut(image, _shift(self.mask, motion), follow if steady_light and not part else band,
                                previous, motion, sure_background=scenery | self._outside_rest())
        if found is None and not (self.resting and steady_light):
            motion = None
            # The moving arm is not the object waiting — unless where the arm is is known: then a moving region
            # of the object's colours is the object, carried in the hand.
            steady = (_same(image, previous, t.changed_level) if previous is not None and robot is None else None)
            found = self._redetect(image, band, scenery, steady)
            if found is not None:
                self.resting = False
        if found is None and not steady_light:
            found = self._held_at_rest(image)
        if found is None:
            self.unseen += 1
            self.velocity *= 0.5
            return np.zeros((self.size[1], self.size[0]), dtype=bool), 0.0
        mask, window, bins, posterior = found
        area = int(np.count_nonzero(mask))
        x1, y1, x2, y2 = window
        inside = mask[y1:y2, x1:x2]
        confidence = float(posterior[inside].mean()) * min(1.0, area / self.reference_area)
        self.velocity = motion if motion is not None else np.zeros(2)
        self.centre, self.mask, self.unseen = _centroid(mask), mask, 0
        if not self.resting:  # moved: once still again and seen well, it is at rest in a new place
            self.still = self.still + 1 if motion is not None and not np.abs(motion).max() > 1 else 0
            if self.still >= t.settle_frames and area >= t.settle_fraction * self.reference_area:
                self._rest(image, mask)
        if area >= 0.5 * self.reference_area:  # a partly hidden object keeps its full extent for the search
            box = mask_box(mask)
            self.extent = np.array([box[2] - box[0], box[3] - box[1]], dtype=np.float64)
        # Only colours already believed to be the object reinforce it, so a leak onto the hand cannot grow.
        believed = inside & (posterior > 0.5) if confidence >= t.confident else None
        # What came in — the arm and hand, their shadows — is learnt anywhere in the window, so that its colours
        # are known before it covers the object or holds it; not from an unsure frame, where the object itself
        # may be what "came in" (pushed to a new place).
        arrived = (~unchanged[y1:y2, x1:x2] & ~(cv2.dilate(inside.astype(np.uint8), disk(2)) > 0)
                   if steady_light and confidence >= t.arrivals_confidence else None)
        if robot is not None and arrived is not None:
            arrived = arrived | robot[y1:y2, x1:x2]
        self.model.update(bins, believed, self._ring(inside), foreground_rate=t.foreground_rate,
                          background_rate=t.background_rate, arrived=arrived)
        if robot is not None:  # the answer is what is seen of it; the track keeps following its whole estimate
            mask = mask & ~robot
        return mask, confidence

    def _unchanged_since_rest(self, image: np.ndarray) -> np.ndarray | None:
        """Pixels that show what they showed in the rest frame; None when the light itself changed (disco:
        most of the view changes every frame, and "unchanged" would say nothing about objects)."""
        t = self.tuning
        same = _same(image, self.rest_image, t.rest_level, relative=t.change_relative, least=t.change_least)
        return same if np.mean(same[::4, ::4]) >= t.steady_light_fraction else None

    def _still_visible(self, image: np.ndarray, unchanged: np.ndarray):
        """The rest silhouette's pixels that show what they showed at rest; None when too little is left."""
        t = self.tuning
        box = mask_box(self.rest_mask)
        if box is None:
            return None
        w, h = self.size
        x1, y1 = max(0, int(box[0]) - 2), max(0, int(box[1]) - 2)
        x2, y2 = min(w, int(box[2]) + 2), min(h, int(box[3]) + 2)
        crop = image[y1:y2, x1:x2]
        seen = self.rest_mask[y1:y2, x1:x2] & unchanged[y1:y2, x1:x2]
        if self._robot is not None:
            # Told where the robot is, a rest pixel that only darkened and is not the robot is the object in
            # the hand's shadow (without the robot mask it may be a dark finger over it: counted hidden).
            seen |= self.rest_mask[y1:y2, x1:x2] & _darkened(crop, self.rest_image[y1:y2, x1:x2])
            seen &= ~self._robot[y1:y2, x1:x2]
        seen = _without_specks(seen, t.speck_px)
        if np.count_nonzero(seen) < t.min_visible_px:
            return None
        mask = np.zeros((h, w), dtype=bool)
        mask[y1:y2, x1:x2] = seen
        bins = colour_bins(crop)
        return mask, (x1, y1, x2, y2), bins, self.model.posterior(bins, against_arrivals=self.steady_light)

    def _back_at_rest(self, image: np.ndarray, unchanged: np.ndarray) -> bool:
        """Whether an object taken to be moving shows again, as it did, where it rested: an arm sweeping over
        it looked like motion, and a cut of what showed after it passed kept only part of the object (a ball
        cut to its highlight never regrew). The track must still be there: a white cup carried off a white
        table leaves its rest place looking as it did, but its track went with it."""
        t = self.tuning
        last, rest = np.count_nonzero(self.mask), np.count_nonzero(self.rest_mask)
        if rest == 0 or not self._track_at_rest_place():
            return False
        found = self._still_visible(image, unchanged)
        # ...and shows more of the object there than the track holds: an object shifting inside its silhouette
        # in the hand shows less of it unchanged than the cut that follows it.
        return found is not None and np.count_nonzero(found[0]) >= max(t.back_visible_fraction * rest, last)

    def _track_at_rest_place(self) -> bool:
        """Whether the track is (nearly all) inside the rest silhouette grown by the rest margin."""
        last = np.count_nonzero(self.mask)
        near = cv2.dilate(self.rest_mask.astype(np.uint8), disk(self.tuning.rest_margin_px)) > 0
        return last > 0 and np.count_nonzero(self.mask & near) >= self.tuning.back_inside_fraction * last

    def _held_at_rest(self, image: np.ndarray):
        """Under a changing light, the rest silhouette when the track was last there and the object's outline
        still shows there (its edges, not its colours: the disco light recolours the object and the cut and the
        colour search lose it while it has not moved); None otherwise. The robot's pixels are left out."""
        t = self.tuning
        if not self._track_at_rest_place():
            return None
        box = mask_box(self.rest_mask)
        w, h = self.size
        pad = t.ring_px
        x1, y1 = max(0, int(box[0]) - pad), max(0, int(box[1]) - pad)
        x2, y2 = min(w, int(box[2]) + pad), min(h, int(box[3]) + pad)
        free = np.ones((y2 - y1, x2 - x1), dtype=bool) if self._robot is None else ~self._robot[y1:y2, x1:x2]
        free &= cv2.dilate(self.rest_mask[y1:y2, x1:x2].astype(np.uint8), disk(pad)) > 0
        if np.count_nonzero(free) < t.back_visible_fraction * np.count_nonzero(self.rest_mask):
            return None
        now, then = (_edges(frame[y1:y2, x1:x2])[free] for frame in (image, self.rest_image))
        now, then = now - now.mean(), then - then.mean()
        agreement = float((now * then).sum() / (np.sqrt((now ** 2).sum() * (then ** 2).sum()) + 1e-6))
        if agreement < t.held_outline:
            return None
        mask = self.rest_mask if self._robot is None else self.rest_mask & ~self._robot
        if np.count_nonzero(mask) < t.min_visible_px:
            return None
        self.resting = True
        bins = colour_bins(image[y1:y2, x1:x2])
        # The colours say nothing under this light: the confidence is the outline's agreement, halved so that the
        # frame teaches the colour model nothing (below `confident`).
        return mask, (x1, y1, x2, y2), bins, np.full(bins.shape, agreement * 0.5, np.float32)

    def _outside_rest(self) -> np.ndarray:
        """Pixels an object at rest cannot cover: outside its rest silhouette grown by a margin. The arm and
        hand reaching for it, coloured like it or not, mostly lie there. (Once moving, the object tilts in the
        hand, so the silhouette no longer bounds it.)"""
        if not self.resting:
            return np.zeros_like(self.rest_mask)
        return ~(cv2.dilate(self.rest_mask.astype(np.uint8), disk(self.tuning.rest_margin_px)) > 0)

    def _measure_motion(self, previous: np.ndarray, image: np.ndarray) -> np.ndarray:
        """The object's shift since the last frame: where the last mask's pixels match the new frame best
        (masked sum of squared differences over shifts around the constant-velocity prediction). Measured rather
        than predicted, so that a lift started by the hand is followed from its first frame."""
        t = self.tuning
        box = mask_box(self.mask)
        if previous is None or box is None or np.count_nonzero(self.mask) < t.min_match_px:
            return self.velocity
        w, h = self.size
        x1, y1, x2, y2 = (int(v) for v in box)
        template = previous[y1:y2, x1:x2]
        weight = np.repeat(self.mask[y1:y2, x1:x2, None], 3, axis=2).astype(np.float32)
        reach = int(max(t.motion_min_px, t.motion_scale * float(self.extent.max())))
        px, py = (int(round(v)) for v in self.velocity)
        sx1, sy1 = x1 + px - reach, y1 + py - reach
        sx2, sy2 = x2 + px + reach, y2 + py + reach
        cx1, cy1, cx2, cy2 = max(0, sx1), max(0, sy1), min(w, sx2), min(h, sy2)
        if cx2 - cx1 < x2 - x1 or cy2 - cy1 < y2 - y1:
            return self.velocity
        cost = cv2.matchTemplate(image[cy1:cy2, cx1:cx2].astype(np.float32), template.astype(np.float32),
                                 cv2.TM_SQDIFF, mask=weight)
        dy, dx = np.unravel_index(int(np.argmin(cost)), cost.shape)
        best = np.array([cx1 + dx - x1, cy1 + dy - y1], dtype=np.float64)
        # Squared differences let an occluder sweeping over the object pull the match; the shift under which
        # more of the object's pixels stay the same wins, and on a tie none (the object waits for the hand; an
        # occluder of its own colour over all of it matches as well unmoved as moved).
        candidates = [np.zeros(2), best]
        kept = [self._matching(previous, image, shift) for shift in candidates]
        return candidates[int(np.argmax(kept))]

    def _matching(self, previous: np.ndarray, image: np.ndarray, shift: np.ndarray) -> int:
        """How many pixels of the last mask, moved by `shift`, show the colour they showed."""
        box = mask_box(self.mask)
        if box is None:
            return 0
        x1, y1, x2, y2 = (int(v) for v in box)
        ys, xs = np.nonzero(self.mask[y1:y2, x1:x2])
        ys, xs = ys + y1, xs + x1
        dx, dy = (int(round(v)) for v in shift)
        w, h = self.size
        inside = (xs + dx >= 0) & (xs + dx < w) & (ys + dy >= 0) & (ys + dy < h)
        ys, xs = ys[inside], xs[inside]
        now, before = image[ys + dy, xs + dx], previous[ys, xs]
        change = cv2.absdiff(now, before).max(axis=1)
        t = self.tuning
        if not self.steady_light:  # the light itself changes the colours from frame to frame
            return int(np.count_nonzero(change <= t.changed_level))
        bright = np.maximum(now.max(axis=1), before.max(axis=1)).astype(np.float32)
        allowed = np.clip(t.change_relative * bright, t.change_least, t.changed_level)
        return int(np.count_nonzero(change <= allowed))

    def _visible(self, area: int, followed: bool) -> bool:
        t = self.tuning
        least = t.min_visible_px if followed else max(t.min_visible_px, t.min_visible_fraction * self.reference_area)
        return least <= area <= t.max_growth * self.reference_area

    def _recut(self, image: np.ndarray, predicted: np.ndarray, band: float, previous: np.ndarray | None = None,
               motion: np.ndarray | None = None, *, sure_background: np.ndarray | None = None):
        """GrabCut around the predicted mask; None when too little (or far too much) of the object is left.

        With the previous frame, the part of the prediction whose colour changed since (after the predicted
        motion) is an occluder arriving — the hand over a dark object on a dark table has the object's colours,
        but it moves while the object waits — and is background; the unchanged inside is surely the object."""
        box = mask_box(predicted)
        if box is None:
            return None
        w, h = self.size
        margin = band + 2
        x1, y1 = int(max(0, box[0] - margin)), int(max(0, box[1] - margin))
        x2, y2 = int(min(w, box[2] + margin)), int(min(h, box[3] + margin))
        crop, prior = image[y1:y2, x1:x2], predicted[y1:y2, x1:x2]
        bins = colour_bins(crop)
        posterior = self.model.posterior(bins, against_arrivals=self.steady_light)
        labels = np.full(prior.shape, BACKGROUND, np.uint8)
        labels[cv2.dilate(prior.astype(np.uint8), disk(int(band))) > 0] = PROBABLY_BACKGROUND
        labels[prior] = PROBABLY_FOREGROUND
        if previous is not None and motion is not None:
            before = _moved_window(previous, motion, (x1, y1, x2, y2))
            changed = cv2.morphologyEx((~_same(crop, before, self.tuning.changed_level)).astype(np.uint8),
                                       cv2.MORPH_OPEN, disk(1)) > 0
            # When most of the object changed, the object itself moved (unpredicted): that is no occluder.
            if np.count_nonzero(prior & changed) <= self.tuning.moved_fraction * np.count_nonzero(prior):
                labels[prior & changed] = BACKGROUND
                steady = cv2.erode((prior & ~changed).astype(np.uint8), disk(2)) > 0
                labels[steady] = FOREGROUND
        labels[posterior < self.tuning.veto_posterior] = BACKGROUND
        if sure_background is not None:
            labels[sure_background[y1:y2, x1:x2]] = BACKGROUND
        cut = cut_labels(crop, labels, self.tuning.iterations)
        cut = clean(cut, prior, open_radius=1) if cut.any() else cut
        if not self._visible(int(np.count_nonzero(cut)), followed=motion is not None):
            return None
        mask = np.zeros((h, w), dtype=bool)
        mask[y1:y2, x1:x2] = cut
        return mask, (x1, y1, x2, y2), bins, posterior

    def _redetect(self, image: np.ndarray, band: float, scenery: np.ndarray, steady: np.ndarray | None,
                  least: float = 0.0):
        """The object's colours near the prediction, in a window that grows while it is not seen, re-cut."""
        t = self.tuning
        centre = self.centre + self.velocity
        margin = t.search_scale * float(self.extent.max()) + t.search_growth_px * self.unseen
        x1, y1, x2, y2 = self._around(centre, margin)
        bins = colour_bins(image[y1:y2, x1:x2])
        posterior = self.model.posterior(bins, against_arrivals=self.steady_light)
        smooth = cv2.blur(posterior, (5, 5))
        likely = (smooth > t.found_posterior) & ~scenery[y1:y2, x1:x2]  # what did not change since rest is not it
        if self._robot is not None and self.steady_light:
            # An object coming into view in the hand (lifted from behind the arm, out of the closed fingers) shows
            # first beside the robot, in colours it shares with a patterned cover or that the arm's model has not
            # seen (posterior near 0.5). There, what changed since rest and is no shadow is taken at a lower bar.
            near = cv2.dilate(self._robot[y1:y2, x1:x2].astype(np.uint8), disk(t.hand_contact_px)) > 0
            shadow = _darkened(image[y1:y2, x1:x2], self.rest_image[y1:y2, x1:x2])
            likely |= (smooth > t.carried_posterior) & near & ~shadow & ~scenery[y1:y2, x1:x2]
        if steady is not None:
            likely &= steady[y1:y2, x1:x2]
        if self._robot is not None:
            likely &= ~self._robot[y1:y2, x1:x2]
        count, labels, stats, centroids = cv2.connectedComponentsWithStats(likely.astype(np.uint8), connectivity=8)
        if count <= 1:
            return None
        area = stats[1:, cv2.CC_STAT_AREA].astype(np.float64)
        distance = np.linalg.norm(centroids[1:] - (centre - [x1, y1]), axis=1)
        sigma = max(float(self.extent.max()), 16.0) * (1.0 + 0.25 * self.unseen)
        # About the remembered size scores best, so that a large patch of a similar colour does not win.
        score = np.minimum(area, self.reference_area) * np.exp(-0.5 * (distance / sigma) ** 2)
        score[area < max(t.min_visible_px, t.min_visible_fraction * self.reference_area, least)] = 0
        if score.max() <= 0:
            return None
        seed = np.zeros((self.size[1], self.size[0]), dtype=bool)
        seed[y1:y2, x1:x2] = labels == 1 + int(np.argmax(score))
        found = self._recut(image, seed, band, sure_background=scenery)
        if found is None and self._robot is not None and self.steady_light and not self.resting:
            # GrabCut wipes out a sliver — what shows of a lifted object beside the fingers — whose outline costs
            # more than its few pixels' colours gain; a region of the object's colours touching the hand is the
            # answer then (one away from it is more likely scenery of a shared colour). Only for an object seen
            # moving: one hidden at rest under the hand is there, not beside it; and not under a changing light,
            # whose colours say too little (an object lost there is better held where it rested).
            touching = cv2.dilate(self._robot[y1:y2, x1:x2].astype(np.uint8), disk(t.hand_contact_px)) > 0
            touched = np.unique(labels[touching & (labels > 0)])
            score[np.setdiff1d(np.arange(len(score)), touched - 1)] = 0
            score[area > t.sliver_fraction * self.reference_area] = 0  # GrabCut's refusal of more means something
            if score.max() > 0:
                region = labels == 1 + int(np.argmax(score))
                if float(posterior[region].mean()) >= t.sliver_posterior:
                    seed[y1:y2, x1:x2] = region
                    found = seed, (x1, y1, x2, y2), bins, posterior
        return found


def _same(image: np.ndarray, before: np.ndarray, level: int, relative: float = 0.0, least: int = 0) -> np.ndarray:
    """Pixels whose every channel is within `level` of `before` — with `relative`, within that share of the
    brighter of the two (at least `least`) where that is less: a black ball pushed over a black pad changes its
    pixels by a few levels, which is a change there."""
    change = cv2.absdiff(image, before)
    change = cv2.max(cv2.max(change[..., 0], change[..., 1]), change[..., 2])
    if relative <= 0.0:
        return change <= level
    bright = cv2.max(image, before)
    bright = cv2.max(cv2.max(bright[..., 0], bright[..., 1]), bright[..., 2])
    allowed = cv2.min(cv2.max(cv2.convertScaleAbs(bright, alpha=relative), least), level)
    return change <= allowed


def _edges(image: np.ndarray) -> np.ndarray:
    """Gradient magnitude of the grey image: where outlines are, whatever colour the light gives them."""
    grey = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY).astype(np.float32)
    return cv2.magnitude(cv2.Sobel(grey, cv2.CV_32F, 1, 0), cv2.Sobel(grey, cv2.CV_32F, 0, 1))


def _darkened(image: np.ndarray, before: np.ndarray, least: float = 0.25) -> np.ndarray:
    """Pixels darker than `before` in every channel by about one factor (a shadow keeps the hue), at least
    by `least` of their brightness."""
    a, b = image.astype(np.float32) + 1.0, before.astype(np.float32) + 1.0
    ratio = a / b
    low, high = ratio.min(axis=2), ratio.max(axis=2)
    return (high <= 1.0 - least) & (high - low <= 0.25)


def _without_specks(mask: np.ndarray, least: int) -> np.ndarray:
    count, labels, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    keep = np.zeros(count, dtype=bool)
    keep[1:] = stats[1:, cv2.CC_STAT_AREA] >= least
    return keep[labels]


def _centroid(mask: np.ndarray) -> np.ndarray:
    m = cv2.moments(np.ascontiguousarray(mask).view(np.uint8), binaryImage=True)
    return np.array([m["m10"] / m["m00"], m["m01"] / m["m00"]])


def _shift(mask: np.ndarray, offset: np.ndarray) -> np.ndarray:
    dx, dy = (int(round(v)) for v in offset)
    if dx == 0 and dy == 0:
        return mask
    h, w = mask.shape
    out = np.zeros_like(mask)
    out[max(0, dy):h + min(0, dy), max(0, dx):w + min(0, dx)] = mask[max(0, -dy):h - max(0, dy),
                                                                     max(0, -dx):w - max(0, dx)]
    return out


def _moved_window(image: np.ndarray, offset: np.ndarray, window: tuple[int, int, int, int]) -> np.ndarray:
    """The window of `image` shifted by `offset` (what the window showed before a move by `offset`)."""
    dx, dy = (int(round(v)) for v in offset)
    x1, y1, x2, y2 = window
    h, w = image.shape[:2]
    if 0 <= x1 - dx and x2 - dx <= w and 0 <= y1 - dy and y2 - dy <= h:
        return image[y1 - dy:y2 - dy, x1 - dx:x2 - dx]
    return _shift_image(image, offset)[y1:y2, x1:x2]


def _shift_image(image: np.ndarray, offset: np.ndarray) -> np.ndarray:
    dx, dy = (int(round(v)) for v in offset)
    if dx == 0 and dy == 0:
        return image
    return cv2.warpAffine(image, np.float32([[1, 0, dx], [0, 1, dy]]), (image.shape[1], image.shape[0]),
                          borderMode=cv2.BORDER_REPLICATE)


class ClassicalTracker:
    name = "classical"

    def __init__(self, tuning: TrackerTuning = TrackerTuning()) -> None:
        self.tuning = tuning

    def start(self, image: np.ndarray, mask: np.ndarray) -> ClassicalTrack:
        return ClassicalTrack(image, mask, self.tuning)
