"""What a prompt or instruction asks for, and how well each seen object fits it.

A request is a set of colour words, place words (right/left/middle/front/back) and a noun phrase ("bottles",
"edible objects, including food and drinks"); it is for one object ("grasp the blue yogurt in the middle") or
for all that fit ("all green objects", "all food"), and "clear the table" asks for every object. Nouns are
matched to what an object's shape usually is (`scene_vision.SHAPE_THINGS`) by sentence embedding, so
"drink" finds the bottle-shaped object without a list of synonyms.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np

from .embedding import Embedder
from .scene_vision import COLOUR_NAMES, PLACE_BOUNDS, SHAPE_NAMES, SHAPE_THINGS, SeenObject

PLACE_WORDS = {"right": "right", "left": "left", "middle": "center", "center": "center", "centre": "center",
               "front": "front", "near": "front", "back": "back", "far": "back", "behind": "back"}  # fmt: skip
# Words for a two-colour pattern: an object seen with one (`SeenObject.patterned`) scores PATTERN_WEIGHT more
# (grounding, seeds 0-2 of the three unseen sets: 4 instructions gained, 2 lost; a weight of 2 lost 6 more, and
# a cost for a patterned object named without a pattern word lost two-tone ones and multi-coloured toys).
PATTERN_WORDS = {"striped", "stripy", "checkered", "chequered", "checked", "polka-dot", "dotted", "spotted",
                 "patterned", "plaid"}  # fmt: skip
PATTERN_WEIGHT = 1.0
COLOUR_ALIASES = {"gray": "grey", "violet": "purple"}
ALL_WORDS = {"all", "every", "each", "everything", "clear", "remove"}
EVERYTHING_PHRASES = ("clear the table", "everything", "all objects", "all the objects", "all items",
                      "all things", "every object", "remove all")  # fmt: skip
# Words that carry no object meaning in a grasping prompt.
FILLER = {"grasp", "grab", "pick", "up", "take", "the", "a", "an", "all", "of", "on", "in", "at", "to", "and",
          "please", "robot", "table", "side", "object", "objects", "item", "items", "thing", "things", "one",
          "ones", "every", "each", "that", "are", "is", "from", "next", "including", "with", "it", "them",
          "located", "position", "corner", "shaped", "like", "colored", "coloured", "small", "large", "big",
          "medium", "tall", "short", "round", "long", "flat", "box-like", "bottle-like", "cylindrical",
          "object,", "clear"} | set(PLACE_WORDS)  # fmt: skip
COLOUR_MARGIN = 18.0  # Lab distance: an object counts as colour c when c is within this of its nearest colour
SHAPE_MARGIN = 0.08  # embedding similarity: shapes this close to the best one fit the noun too
CATEGORY_MARGIN = 0.08  # embedding similarity: categories this close to the best one fit the noun too
NOUN_SHARE = 0.4  # an object fits an "all <noun>" request when it is that kind with at least this probability
# ... and may still be one when judging completion: a prompt is not done while an object left is this likely to
# be of the kind (stopping early misses objects; going on costs one more look). Tuned on seed-7 scenes.
LEFT_NOUN_SHARE = 0.25
CONFIDENCE_MARGIN = 0.15  # proposals take the fits this close to the surest one (see `surest`)
SIZE_WORDS = ("small", "medium", "large")
# Where each place word holds, as a span of the objects' spread (0 leftmost/back … 1 rightmost/front): inside
# it the word costs nothing, so two objects "on the left" are told apart by colour and kind, not by which is
# further left; outside it the cost grows with the distance.
PLACE_SPAN_X = {"right": (PLACE_BOUNDS[1], 1.0), "center": PLACE_BOUNDS, "left": (0.0, PLACE_BOUNDS[0])}
PLACE_SPAN_Y = {"front": (PLACE_BOUNDS[1], 1.0), "back": (0.0, PLACE_BOUNDS[0])}
# Weights of the single-object score: colour distance counts per 25 Lab units; a place word costs PLACE_WEIGHT
# per unit of the spread outside its span, so a place word all but rules out objects elsewhere (the eval's
# "on the left" means the left third); the noun's fit, the least reliable cue, counts SHAPE_WEIGHT. Tuned on
# seed-7 scenes of the unseen splits (grounding 78.5 → 81.1% there with spans instead of distances to a point).
# SHAPE_WEIGHT 6 → 4 once the category model had the outline's corners: its wrong guesses on unseen shapes were
# outvoting the named colour (seeds 7/8: +3.3 points over six sets; seeds 0-2: no set lost, lightings +1.1/+2.2).
PLACE_WEIGHT = 25.0
SHAPE_WEIGHT = 4.0


@dataclass(frozen=True)
class Request:
    text: str
    every: bool  # all objects that fit, not one
    colours: frozenset[str] = frozenset()
    places: frozenset[str] = frozenset()
    sizes: frozenset[str] = frozenset()
    noun: str = ""
    patterned: bool = False  # a pattern word: "the striped can"
    everything: bool = False  # "clear the table": no filter at all

    def describe(self) -> str:
        if self.everything:
            return "every object on the table"
        return f"all {self.what()}" if self.every else self.what()

    def what(self) -> str:
        """The things asked for, without "all": "red objects", "bottles", "blue yogurt", "orange object"."""
        return " ".join([*sorted(self.colours), self.noun or ("objects" if self.every else "object")])


def parse_request(text: str) -> Request:
    lowered = text.lower()
    words = re.findall(r"[a-z][a-z'-]*", lowered)
    words = [COLOUR_ALIASES.get(w, w) for w in words]
    colours = frozenset(w for w in words if w in COLOUR_NAMES)
    places = frozenset(PLACE_WORDS[w] for w in words if w in PLACE_WORDS)
    sizes = frozenset(w for w in words if w in SIZE_WORDS)
    everything = any(p in lowered for p in EVERYTHING_PHRASES)
    noun_words = [w for w in words if w not in FILLER and w not in colours]
    every = everything or bool(ALL_WORDS & set(words))
    return Request(text=text, every=every, colours=colours, places=places, sizes=sizes,
                   noun=" ".join(noun_words), patterned=bool(PATTERN_WORDS & set(words)),
                   everything=everything and not colours and not noun_words)


@dataclass
class Matcher:
    embedder: Embedder
    # category → words describing its seen members (categories.CategoryModel.words); empty: shape classes only
    category_words: dict[str, str] = field(default_factory=dict)
    # category → the words describing each of its seen members (categories.CategoryModel.members)
    category_members: dict[str, list[str]] = field(default_factory=dict)
    _shape_cache: dict[str, dict[str, float]] = field(default_factory=dict)
    _category_cache: dict[str, dict[str, dict[str, float]]] = field(default_factory=dict)
    _share_cache: dict[str, dict[str, float]] = field(default_factory=dict)

    def shape_fit(self, noun: str) -> dict[str, float]:
        """Similarity of the noun phrase to what each shape class usually is."""
        if noun not in self._shape_cache:
            self._shape_cache[noun] = {s: self.embedder.similarity(noun, SHAPE_THINGS[s]) for s in SHAPE_NAMES}
        return self._shape_cache[noun]

    def part_fits(self, noun: str) -> dict[str, dict[str, float]]:
        """Similarity of the noun phrase, and of each of its words on its own, to each category: the category's
        closest describing word (a category is as much "food" as its most food-like member)."""
        if noun not in self._category_cache:
            # Each word of the phrase on its own too: "edible food drinks" asks for what is food *or* drink.
            self._category_cache[noun] = {
                p: {c: max(self.embedder.similarity(p, w) for w in _names_and_heads(words))
                    for c, words in self.category_words.items()} for p in _parts(noun)}
        return self._category_cache[noun]

    def category_fit(self, noun: str) -> dict[str, float]:
        """Similarity of the noun phrase to each category: its best over the phrase and its words."""
        fits = self.part_fits(noun).values()
        return {c: max(f[c] for f in fits) for c in self.category_words}

    def shares(self, noun: str) -> dict[str, float]:
        """Of each category's seen members, the share the noun phrase names: a member is named by the phrase or
        one of its words when its closest describing word is within CATEGORY_MARGIN of the best member's. So
        "food" names all fruit but a third of the boxes (the tea box, not the tissue or medicine box), and
        "edible objects, including food and drinks" names the drinks too. Without members (a model file that
        lists none), each category is one member described by all its words."""
        if noun not in self._share_cache:
            members = self.category_members or {c: [w] for c, w in self.category_words.items()}
            named = {c: np.zeros(len(m), dtype=bool) for c, m in members.items()}
            for part in _parts(noun):
                fits = {c: np.array([max(self.embedder.similarity(part, w) for w in _names_and_heads(words))
                                     for words in m]) for c, m in members.items()}
                top = max(f.max() for f in fits.values())
                for c, f in fits.items():
                    named[c] |= f >= top - CATEGORY_MARGIN
            self._share_cache[noun] = {c: float(n.mean()) for c, n in named.items()}
        return self._share_cache[noun]

    def kinds(self, noun: str) -> set[str]:
        """The categories the noun phrase names at least one seen member of."""
        return {c for c, share in self.shares(noun).items() if share > 0}

    def noun_fit(self, noun: str, obj: SeenObject) -> float:
        """≤ 0: how far the object's likely kinds are from the best fit of the noun (0: it is that kind)."""
        if obj.category_probs and self.category_words:
            fit = self.category_fit(noun)
            top = max(fit.values())
            return sum(p * (fit[c] - top) for c, p in obj.category_probs.items() if c in fit)
        fit = self.shape_fit(noun)
        return fit[obj.shape] - max(fit.values())

    def noun_share(self, noun: str, obj: SeenObject) -> float:
        """The probability that the object is a thing the noun names: its category probabilities weighted by the
        share of each category's seen members the noun names (`shares`)."""
        if obj.category_probs and self.category_words:
            shares = self.shares(noun)
            return sum(p * shares.get(c, 0.0) for c, p in obj.category_probs.items())
        return 1.0 if self.noun_fit(noun, obj) >= -SHAPE_MARGIN else 0.0

    def confidence(self, request: Request, obj: SeenObject) -> float:
        """0–1: how sure the object is one an "all ..." request asks for — the weakest of its colour fit (1 when
        a requested colour is its own name, 0 at COLOUR_MARGIN from it) and its noun share."""
        if request.everything:
            return 1.0
        sure = 1.0
        if request.colours:
            d = obj.colour_distances
            gap = min(d[COLOUR_NAMES.index(c)] for c in request.colours) - d.min()
            sure = min(sure, float(np.clip(1.0 - gap / COLOUR_MARGIN, 0.0, 1.0)))
        if request.noun:
            sure = min(sure, self.noun_share(request.noun, obj))
        return sure

    def fits(self, request: Request, obj: SeenObject, noun_share: float = NOUN_SHARE,
             colour_margin: float = COLOUR_MARGIN) -> bool:
        """Whether the object is one of those an "all ..." request asks for (a kind at least `noun_share` likely,
        a colour within `colour_margin` of its own)."""
        if request.everything:
            return True
        if request.colours and not any(has_colour(obj, c, colour_margin) for c in request.colours):
            return False
        if request.noun and self.noun_share(request.noun, obj) < noun_share:
            return False
        return True

    def score(self, request: Request, obj: SeenObject) -> float:
        """How well one object fits a single-object request (higher is better; only the ranking matters)."""
        score = 0.0
        if request.colours:
            score -= min(obj.colour_distances[COLOUR_NAMES.index(c)] for c in request.colours) / 25.0
        if request.noun:
            score += SHAPE_WEIGHT * self.noun_fit(request.noun, obj)
        for place in request.places:  # distance from where the word holds, in the objects' spread
            if place in PLACE_SPAN_X:
                score -= PLACE_WEIGHT * _outside(obj.fx, PLACE_SPAN_X[place])
            else:
                score -= 0.5 * PLACE_WEIGHT * _outside(obj.fy, PLACE_SPAN_Y[place])
        if request.sizes:
            score += 0.5 if obj.size in request.sizes else -0.3
        if request.patterned and obj.patterned:
            score += PATTERN_WEIGHT
        return score

    def best(self, request: Request, objects: list[SeenObject]) -> SeenObject:
        return max(objects, key=lambda o: self.score(request, o))

    def likeliest(self, request: Request, objects: list[SeenObject]) -> SeenObject:
        """The object most likely to be one an "all ..." request asks for, when none `fits`; ties (none likely
        at all) go to the `best` match. By likelihood rather than by `score`'s closeness of words: a sure box is
        as close to "food" as its tea-box member, but only a third of the seen boxes are food. Proposals over
        seeds 0, 1, 2 and 7 gained 24 and lost 15 (docs/planner.md)."""
        return max(objects, key=lambda o: (self.confidence(request, o), self.score(request, o)))


def _names_and_heads(words: str) -> set[str]:
    """A category's describing words with the head noun of each compound: a juice box is a box, a pudding cup
    a cup (English compounds end in their head)."""
    names = {w.strip() for w in words.split(",") if w.strip()}
    return names | {n.split()[-1] for n in names}


def _parts(noun: str) -> list[str]:
    return [noun, *noun.split()] if " " in noun else [noun]


def _outside(value: float, span: tuple[float, float]) -> float:
    return max(span[0] - value, value - span[1], 0.0)


def has_colour(obj: SeenObject, colour: str, margin: float = COLOUR_MARGIN) -> bool:
    d = obj.colour_distances
    return bool(d[COLOUR_NAMES.index(colour)] <= d.min() + margin)


def grasp_order(objects: list[SeenObject]) -> list[SeenObject]:
    """The paper's rules: right, then centre, then left; objects crowded by others last. Small ones go after the
    others of their tier: a small region is often a part seen apart from its object (a cap, a stripe), and a
    grasp aimed at it fails step after step while it stays on the table."""
    return sorted(objects, key=lambda o: (o.crowded, o.size == "small", -o.centre[0]))


def surest(candidates: list[SeenObject], confidence: list[float]) -> list[SeenObject]:
    """The candidates within CONFIDENCE_MARGIN of the surest one: a wrong grasp costs more than a later one, so
    the clear cases go first and the grasp order picks among them."""
    top = max(confidence)
    return [o for o, c in zip(candidates, confidence) if c >= top - CONFIDENCE_MARGIN]


def np_iou(a: np.ndarray, b: np.ndarray) -> float:
    x1, y1 = max(a[0], b[0]), max(a[1], b[1])
    x2, y2 = min(a[2], b[2]), min(a[3], b[3])
    inter = max(0.0, x2 - x1) * max(0.0, y2 - y1)
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return float(inter / union) if union > 0 else 0.0
