"""Scripted, privileged grasping expert: approach -> pre-shape -> descend -> close -> lift, then place.

It knows the object poses and geometry (from the emulator) and re-plans the grasp pose from the current object
pose every control step until the hand closes, so it corrects its own injected noise and small disturbances.
Arm targets come from damped-least-squares IK on the grasp site; every action respects the spec's joint
speed limits, so demonstrations are executable by the robot driver unchanged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from sim_robot.emulator import Emulator
from sim_robot.ik import ArmIK
from sim_robot.spec import CLOSED_ON_NOTHING, ROBOT

# Hand geometry the planner relies on (see assets/robot.xml): fingers curl down at hand x ~ +0.05, the
# thumb stands at x ~ -0.05, so the object is squeezed along the hand's x axis.
_FINGER_INNER_X = 0.048
_MAX_SQUEEZE = 0.095  # [m] widest object span the hand closes around
SIDE_GRASP_HEIGHT = 0.11  # [m] objects at least this tall are grasped from the side
# Round objects this wide are grasped from the side too: from the top the thumb and fingers meet them above
# their equator and squeeze them out (measured: 0/5 top vs 2/5 side on 7.6-8.8 cm balls and fruit).
ROUND_FAMILIES = frozenset({"sphere", "fruit"})
ROUND_SIDE_WIDTH = 0.07  # [m] (width and height)
# Flat bags and flat fruit (kiwis) are grasped from the side with the palm just above the table: from the top
# the fingers, which sweep ~7.7 cm below the palm, close above them.
LOW_SIDE_FAMILIES = frozenset({"bag", "fruit", "capsule"})
LOW_SIDE_HEIGHT = 0.052  # [m]
LOW_SIDE_CAPSULE = 0.042  # [m] lying capsules thinner than this (thicker ones: top grasps hold them better)
LOW_SIDE_PALM_Z = 0.049  # [m] grasp-site height: the palm's lower edge is 4 mm above the table
LIFT = 0.25  # [m] lift of the hand after closing (the metric needs the object's bottom >= 0.10 m up)

# The thumb stays half rotated until the palm is at the object: in opposition it sticks out ~8 cm.
APPROACH_SHAPE = np.array([0.9, 0.2, 0.3, 0.3, 0.3, 0.3])
PRESHAPE = np.array([1.5, 0.2, 0.35, 0.35, 0.35, 0.35])
CLOSED = np.array([1.55, 1.0, 1.6, 1.6, 1.6, 1.6])
OPEN = np.array([0.8, 0.0, 0.0, 0.0, 0.0, 0.0])

# Phase lengths in control steps (20 Hz); about 75 in all, like the paper's demonstrations.
PHASES = (("transfer", 20), ("approach", 10), ("descend", 14), ("close", 12), ("lift", 19))
# After closing on nothing (with `retries`): open a little above where it missed, back to the re-planned
# standoff, and grasp again: what a demonstration has to show for a policy to try again within an attempt.
RETRY_PHASES = (("reopen", 8), ("approach", 12), ("descend", 14), ("close", 12))
REOPEN_RISE = 0.03  # [m] the hand rises while it opens, so the opening fingers do not sweep the object
TOP_PALM_MIN_HEIGHT = 0.075  # [m] palm never lower: the thumb pre-flexed to 0.35 reaches ~7.4 cm below it
# The lowest palm height with the thumb not pre-flexed (~9.5 cm below it); linear in between (0.2: 8.5 cm).
# Objects wider than ~6.5 cm need less than 0.2 for the thumb tip to land behind them (a 7.9-cm tissue box
# and tea boxes were tipped over by a thumb pre-flexed 0.2), so the palm goes higher for them.
_TOP_PALM_MAX_MIN = 0.098  # [m]
FLAT_HEIGHT = 0.05  # [m] top grasps of objects lower than this always use the lowest palm
_THUMB_PRESHAPE_RANGE = (0.0, 0.35)  # thumb flexion before closing, top grasps
_THUMB_TIP_X0, _THUMB_TIP_DX = -0.058, 0.115  # thumb tip x in the hand frame ~ X0 + DX * flexion (flexion < 0.4)
# [m] how far the pre-flexed thumb tip's axis lands behind the object's back side (its radius is ~1 cm): with
# 1.2 cm, noise put it on the top edge of 7.5-8.1-cm boxes, which tipped over or were swept away.
THUMB_CLEARANCE = 0.018


@dataclass(frozen=True)
class GraspPlan:
    kind: str  # "top" or "side"
    hover: np.ndarray  # above the standoff, clear of the objects
    position: np.ndarray  # grasp-site target at contact [m]
    rotation: np.ndarray  # grasp-site orientation (columns: fingers, across, palm normal)
    standoff: np.ndarray  # grasp-site target before the final straight move
    preshape: np.ndarray = field(default_factory=lambda: PRESHAPE.copy())  # hand targets at the end of descend
    approach_shape: np.ndarray = field(default_factory=lambda: APPROACH_SHAPE.copy())  # hand during the approach


def _rot_from_xz(x: np.ndarray, z: np.ndarray) -> np.ndarray:
    x = x / np.linalg.norm(x)
    z = z - x * (x @ z)
    z = z / np.linalg.norm(z)
    return np.column_stack([x, np.cross(z, x), z])


def _yaw_axes(quat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The object's body x and y axes projected onto the table plane."""
    w, x, y, z = quat
    ax = np.array([1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 0.0])
    ay = np.array([2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 0.0])
    return ax / (np.linalg.norm(ax) + 1e-9), ay / (np.linalg.norm(ay) + 1e-9)


# Footprints (hand x = fingers, hand z = approach for side grasps / hand y for top grasps) of the open hand that
# must stay clear of neighbours, in the hand frame [m]: thumb back to fingertips, and across the palm.
_TOP_FOOTPRINT = ((-0.085, 0.155), (-0.055, 0.055))
_SIDE_FOOTPRINT_X = (-0.085, 0.175)
_SIDE_FOOTPRINT_Z = (-0.15, 0.09)  # the approach path behind the palm, thumb/finger reach in front
ROUND_YAW_FAMILIES = frozenset({"cylinder", "can", "bottle", "sphere", "fruit"})
SIDE_MIN_RADIAL = -0.1  # side approach directions pointing back towards the base more than this are not tried
TOP_MAX_SQUEEZE = 0.085  # [m] widest span squeezed from the top
SIDE_UNREACHABLE = 0.05  # [m] IK error (hover + standoff + grasp) above which a tall box is grasped from the top


def _neighbour_points(emulator: Emulator, target: str, min_top: float) -> np.ndarray:
    """Points (N, 2) on the table-plane footprints of the other objects whose top is above `min_top`."""
    pts = []
    g = np.linspace(0.0, 1.0, 5)
    for name in emulator.object_names:
        if name == target:
            continue
        lo, hi = emulator.object_extents(name)
        if hi[2] < min_top:
            continue
        xs, ys = lo[0] + g * (hi[0] - lo[0]), lo[1] + g * (hi[1] - lo[1])
        pts.append(np.stack(np.meshgrid(xs, ys), -1).reshape(-1, 2))
    return np.concatenate(pts) if pts else np.zeros((0, 2))


def _count_inside(pts: np.ndarray, origin: np.ndarray, u: np.ndarray, v: np.ndarray, ur, vr, margin=0.01) -> int:
    if len(pts) == 0:
        return 0
    d = pts - origin[:2]
    a, b = d @ u[:2], d @ v[:2]
    return int(np.sum((a > ur[0] - margin) & (a < ur[1] + margin) & (b > vr[0] - margin) & (b < vr[1] + margin)))


_IK_CACHE: dict[int, ArmIK] = {}


def _reach_error(emulator: Emulator, rot: np.ndarray, targets: list[np.ndarray]) -> float:
    """Summed IK position error [m] of reaching `targets` in turn from home with orientation `rot`."""
    key = id(emulator.model)
    if key not in _IK_CACHE:
        if len(_IK_CACHE) > 8:
            _IK_CACHE.clear()
        _IK_CACHE[key] = ArmIK(emulator.model, "grasp_site", [j.name for j in ROBOT.joints if j.group == "arm"])
    ik = _IK_CACHE[key]
    home = np.asarray(ROBOT.home)[ROBOT.arm_slice]
    q, total = home.copy(), 0.0
    for t in targets:
        r = ik.solve(t, rot, q, qpos=emulator.data.qpos, posture=home, iterations=60)
        q, total = r.q, total + r.pos_error + 0.05 * r.rot_error
    return total


def _ranked_side_candidates(emulator: Emulator, cands: list, centre: np.ndarray, radial: np.ndarray,
                            pts: np.ndarray, z: float, previous: "GraspPlan | None", check_reach: bool) -> list:
    """[(score, approach, squeeze half, depth half, reach error [m])] of the allowed side approaches, best first:
    the least neighbour overlap and most radial, reachable one, or the one closest to `previous`."""
    up = np.array([0.0, 0.0, 1.0])
    scored = []
    for a, squeeze_half, depth_half in cands:
        err = 0.0
        if previous is not None and previous.kind == "side":
            score = float(a @ previous.rotation[:, 2])
        else:
            if a @ radial < SIDE_MIN_RADIAL:
                continue
            f = np.cross(up, a)
            c = max(0.0, _FINGER_INNER_X - squeeze_half - 0.006)
            palm = np.array([centre[0], centre[1], 0.0]) - a * (depth_half + 0.004) - f * c
            hits = _count_inside(pts, palm, f, a, _SIDE_FOOTPRINT_X, _SIDE_FOOTPRINT_Z)
            score = float(a @ radial) - 0.2 * hits
            if check_reach:
                g = palm + np.array([0.0, 0.0, z])
                so = g - a * 0.10 + np.array([0, 0, 0.02])
                hov = so.copy()
                hov[2] = max(so[2], emulator.highest_object_top() + 0.13)
                err = _reach_error(emulator, _rot_from_xz(f, a), [hov, so, g])
                score -= 20.0 * err
        scored.append((score, a, squeeze_half, depth_half, err))
    return sorted(scored, key=lambda t: -t[0])


@dataclass(frozen=True)
class GraspStrategy:
    """Which of the planner's grasps to take: its kind ("top" or "side"; None: the planner's own choice by the
    object's shape) and the rank of the approach direction among those scored for that kind (0: the best)."""

    kind: str | None = None
    rank: int = 0
    yaw: float = 0.0  # [rad] turn of the approach (side) or finger direction (top) about the vertical


def _pick(ranked: list, strategy: GraspStrategy, previous: "GraspPlan | None"):
    if not ranked:
        return None
    # Re-planning keeps the direction closest to the previous plan's, which `ranked` already puts first.
    return ranked[0] if previous is not None else ranked[min(strategy.rank, len(ranked) - 1)]


def plan_grasp(emulator: Emulator, target: str, offset: np.ndarray | None = None, yaw_noise: float = 0.0,
               previous: "GraspPlan | None" = None, check_reach: bool = True,
               strategy: GraspStrategy = GraspStrategy()) -> GraspPlan:
    """Grasp pose for the object's current pose: top grasp for low objects, side grasp for tall ones.

    Among the squeeze directions the hand can take (both signs of both horizontal axes where the object fits,
    more yaws for round objects), the one whose open hand and approach path overlap the fewest neighbours
    wins, ties going to the direction pointing away from the base. With `previous`, the direction closest to
    the previous plan's is kept (so re-planning every step does not flip between directions)."""
    pos, quat = emulator.object_pose(target)
    half = emulator.object_half_extents(target)
    lo, hi = emulator.object_extents(target)
    centre = (lo + hi) / 2
    height = hi[2] - max(lo[2], 0.0)
    ax, ay = _yaw_axes(quat)
    radial = np.array([centre[0], centre[1], 0.0])
    radial /= np.linalg.norm(radial)
    # The squeeze direction is the object's smaller horizontal axis; fingers point away from the base.
    small, large, s_half, l_half = (ax, ay, half[0], half[1]) if half[0] <= half[1] else (ay, ax, half[1], half[0])
    down = np.array([0.0, 0.0, -1.0])
    up = np.array([0.0, 0.0, 1.0])
    family = _family(emulator, target)
    round_wide = family in ROUND_FAMILIES and 2 * s_half >= ROUND_SIDE_WIDTH and height >= ROUND_SIDE_WIDTH
    low = (family in LOW_SIDE_FAMILIES and height < LOW_SIDE_HEIGHT and (family != "fruit" or l_half > 1.15 * s_half)
           and (family != "capsule" or height < LOW_SIDE_CAPSULE))
    round_yaw = family in ROUND_YAW_FAMILIES and l_half < 1.05 * s_half
    kind = strategy.kind or ("side" if (height >= SIDE_GRASP_HEIGHT or round_wide or low) else "top")
    if kind == "side":
        z = LOW_SIDE_PALM_Z if low else float(np.clip(0.45 * height, 0.055, 0.11))
        pts = _neighbour_points(emulator, target, z - 0.06)
        # (approach direction, squeeze half, depth half)
        cands = []
        for axis, squeeze_half, depth_half in ((large, s_half, l_half), (small, l_half, s_half)):
            if 2 * squeeze_half > _MAX_SQUEEZE:
                continue
            for sign in (1.0, -1.0):
                cands.append((sign * axis, squeeze_half, depth_half))
        if round_yaw:
            cands = [(_rotate_z(radial, k * math.radians(15)), s_half, s_half) for k in range(-6, 7)]
        if not cands:
            raise ValueError(f"{target!r}: no side grasp fits (both horizontal spans > {_MAX_SQUEEZE} m)")
        best = _pick(_ranked_side_candidates(emulator, cands, centre, radial, pts, z, previous, check_reach),
                     strategy, previous)
        # Tall boxes close to the base: the arm cannot fold enough to hold the palm vertical 10 cm in front of
        # them, and going there anyway sweeps them over. From the top the hand squeezes their upper part.
        tall = not (round_wide or low) and 2 * s_half <= TOP_MAX_SQUEEZE
        if strategy.kind is None and tall and (previous.kind == "top" if previous is not None else
                     best is not None and best[4] > SIDE_UNREACHABLE):
            kind = "top"
    if kind == "side":
        if best is None:  # nothing reachable from the front: the most radial one
            best = max(((float(a @ radial), a, sh, dh, 0.0) for a, sh, dh in cands), key=lambda t: t[0])
        _, approach, squeeze_half, depth_half = best[:4]
        approach = _rotate_z(approach, yaw_noise + strategy.yaw)
        fingers = np.cross(up, approach)
        rot = _rot_from_xz(fingers, approach)
        # Low objects: the palm (vertical, 9 cm tall) almost touches the table, so the lowest finger and the
        # thumb squeeze them at 1.5-4 cm height, near their middle.
        c = max(0.0, _FINGER_INNER_X - squeeze_half - 0.006)
        grasp = np.array([centre[0], centre[1], z]) - approach * (depth_half + 0.004) - fingers * c
        standoff = grasp - approach * 0.10 + np.array([0, 0, 0.02])
        # The thumb tip, flexed, would land on wide objects' near side: flex it only as far as it stays behind.
        back = c - squeeze_half
        thumb_flexion = float(np.clip((back - THUMB_CLEARANCE - _THUMB_TIP_X0) / _THUMB_TIP_DX, 0.0, PRESHAPE[1]))
    else:
        cands = [(sign * small, s_half) for sign in (1.0, -1.0)]
        if 2 * l_half <= TOP_MAX_SQUEEZE:
            cands += [(sign * large, l_half) for sign in (1.0, -1.0)]
        if round_yaw:
            cands = [(_rotate_z(radial, k * math.radians(30)), s_half) for k in range(-4, 5)]
        palm_guess = max(hi[2] + 0.004, TOP_PALM_MIN_HEIGHT)
        pts = _neighbour_points(emulator, target, palm_guess - 0.085)
        scored = []
        for f, sh in cands:
            if previous is not None and previous.kind == "top":
                score = float(f @ previous.rotation[:, 0])
            else:
                if f @ radial < -0.5:
                    continue
                c = max(0.0, _FINGER_INNER_X - sh - 0.006)
                palm = np.array([centre[0], centre[1], 0.0]) - f * c
                hits = _count_inside(pts, palm, f, np.cross(up, f), *_TOP_FOOTPRINT)
                score = 0.5 * float(f @ radial) - 0.2 * hits - (0.3 if sh > s_half + 1e-6 else 0.0)
                if check_reach:
                    g = palm + np.array([0.0, 0.0, palm_guess])
                    hov = g + np.array([0.0, 0.0, max(0.10, emulator.highest_object_top() + 0.13 - g[2])])
                    score -= 20.0 * _reach_error(emulator, _rot_from_xz(f, down), [hov, g])
            scored.append((score, f, sh))
        best = _pick(sorted(scored, key=lambda t: -t[0]), strategy, previous)
        _, fingers, sq_half = best  # type: ignore[misc]
        fingers = _rotate_z(fingers, yaw_noise + strategy.yaw)
        rot = _rot_from_xz(fingers, down)
        c = max(0.0, _FINGER_INNER_X - sq_half - 0.006)
        # Pre-flex the thumb as far as the object's back side allows (its tip must land behind the object):
        # the more it is flexed, the less it hangs below the palm and the lower the palm may go, so the
        # fingers and thumb reach below the middle of short objects instead of squeezing them out upwards.
        back = c - sq_half  # object's back side in the hand's x [m]
        thumb_flexion = float(np.clip((back - THUMB_CLEARANCE - _THUMB_TIP_X0) / _THUMB_TIP_DX,
                                      *_THUMB_PRESHAPE_RANGE))
        if height < FLAT_HEIGHT:  # flat and wide (bags): the lowest palm matters more than the thumb landing
            thumb_flexion = _THUMB_PRESHAPE_RANGE[1]
        lo_f, hi_f = _THUMB_PRESHAPE_RANGE
        palm_min = TOP_PALM_MIN_HEIGHT + (hi_f - thumb_flexion) / (hi_f - lo_f) * (_TOP_PALM_MAX_MIN - TOP_PALM_MIN_HEIGHT)
        top = hi[2]
        grasp = np.array([centre[0], centre[1], max(top + 0.004, palm_min)]) - fingers * c
        standoff = grasp + np.array([0.0, 0.0, 0.10])
    if offset is not None:
        grasp = grasp + offset
        standoff = standoff + offset
    hover = standoff.copy()
    # High enough that fingers and thumb, hanging up to ~10 cm below the site while the hand turns, clear
    # every object on the way.
    hover[2] = max(standoff[2], emulator.highest_object_top() + 0.13)
    preshape = PRESHAPE.copy()
    approach_shape = APPROACH_SHAPE.copy()
    preshape[1] = thumb_flexion
    approach_shape[1] = min(approach_shape[1], thumb_flexion)
    if kind == "side" and z < 0.07:
        # Half rotated, the thumb would point down into the table; standing out it points at the object.
        approach_shape[0] = PRESHAPE[0]
    return GraspPlan(kind=kind, position=grasp, rotation=rot, standoff=standoff, hover=hover, preshape=preshape,
                     approach_shape=approach_shape)


def _family(emulator: Emulator, target: str) -> str | None:
    """The target's shape family from the scene (None for scenes without the library's shape models)."""
    try:
        return str(emulator.scene.object(target).shape.family)
    except (AttributeError, KeyError, LookupError, ValueError):
        return None


def _rotate_z(v: np.ndarray, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]])


def _smooth(t: float) -> float:
    t = min(max(t, 0.0), 1.0)
    return t * t * (3 - 2 * t)


def _slerp_mat(r0: np.ndarray, r1: np.ndarray, t: float) -> np.ndarray:
    from scipy.spatial.transform import Rotation, Slerp

    return Slerp([0, 1], Rotation.from_matrix([r0, r1]))(t).as_matrix()


@dataclass
class NoiseConfig:
    """Seeded perturbations that make demonstrations diverse but keep them recoverable."""

    position: float = 0.006  # [m] std of the grasp-pose offset (x, y), half of it in z
    yaw: float = math.radians(5.0)  # [rad] std of the squeeze-direction yaw
    action: float = 0.004  # [rad] std of per-step arm target noise
    timing: int = 2  # +- control steps per phase

    @classmethod
    def none(cls) -> "NoiseConfig":
        return cls(position=0.0, yaw=0.0, action=0.0, timing=0)


# Alternatives the look-ahead tries, in order, after the planner's own choice: lower-ranked approach directions
# of the same kind, each kind forced, then the approach turned 20 degrees either way. In clutter a neighbour
# can stand in the only approach the shape-based choice allows: of the 13 clutter scenes (of 200) the planner's
# own grasp failed in, these lifted and held the target in 12 (sim_robot/README.md).
_TURN = math.radians(20.0)
_ALTERNATIVES = (GraspStrategy(rank=1), GraspStrategy(rank=2),
                 *(GraspStrategy(kind=k, rank=r) for k in ("side", "top") for r in (0, 1)),
                 *(GraspStrategy(kind=k, yaw=y) for k in (None, "top") for y in (_TURN, -_TURN)))
LOOKAHEAD_HOLD_S = 1.0  # [s] a trial counts when the target is lifted and still held this long

# Taking over a hand that another policy moved (`Expert(takeover=True)`): the expert goes on from the phase the
# hand is in rather than from the start, so the demonstration shows the nearest way to the grasp from there.
TAKEOVER_CLOSING = 0.5  # finger closure above which the other policy had begun to close the hand
TAKEOVER_AT_GRASP = 0.02  # [m] a closing hand this near the grasp position closes there; further, it retries
TAKEOVER_BESIDE = 0.04  # [m] a hand below its standoff and this far beside its grasp rises to the standoff first
_APPROACH_SPEED = 0.008  # [m per control step] of a taken-over approach (about the expert's own)
_DESCEND_SPEED = 0.10 / 14  # [m per control step]: the expert's descent covers ~10 cm in 14 steps


def takeover_phases(plan: GraspPlan, site: np.ndarray, closure: float) -> list[tuple[str, int]]:
    """The expert's remaining phases for a hand at `site` [m] with its fingers `closure` closed, planning `plan`:
    a hand that has begun to close closes (at the grasp) or opens and grasps again (beside it); a hand above its
    standoff, or below it but far beside the grasp, approaches the standoff and descends; a hand on its way down
    near the grasp descends from where it is."""
    lengths = dict(PHASES)
    if closure > TAKEOVER_CLOSING:
        if np.linalg.norm(site - plan.position) <= TAKEOVER_AT_GRASP:
            return [("close", lengths["close"]), ("lift", lengths["lift"])]
        return [*RETRY_PHASES, ("lift", lengths["lift"])]
    to_grasp = plan.position - site
    approach_axis = plan.rotation[:, 2]  # the palm normal: down for top grasps, towards the object for side ones
    past_standoff = (site - plan.standoff) @ approach_axis > 0.01
    beside = np.linalg.norm(to_grasp - (to_grasp @ approach_axis) * approach_axis)
    if past_standoff and beside <= TAKEOVER_BESIDE:
        steps = int(np.clip(math.ceil(np.linalg.norm(to_grasp) / _DESCEND_SPEED), 4, lengths["descend"]))
        return [("descend", steps), ("close", lengths["close"]), ("lift", lengths["lift"])]
    approach = int(np.clip(math.ceil(np.linalg.norm(plan.standoff - site) / _APPROACH_SPEED), 4, 2 * lengths["approach"]))
    return [("approach", approach), ("descend", lengths["descend"]), ("close", lengths["close"]),
            ("lift", lengths["lift"])]


class Expert:
    """Closed-loop scripted grasp of one target; `act` once per control step until `done`.

    With `lookahead` (the default) the expert, which is privileged, first tries its grasp in a private copy of
    the world (`Emulator.fork`) and, when that trial does not lift the target, tries its alternative grasps
    there until one does; it then executes the first that worked (its planned grasp when none did). Nothing
    is undone in the real world: it plans once, by simulation, and acts once.

    With `retries` the expert, when its hand closes on nothing (`Emulator.finger_closure`), opens it, goes
    back to the re-planned standoff and grasps again, at most that many times (`retried` counts them).

    With `takeover` the expert takes over a hand another policy has moved: it starts from the commanded targets
    (not the measured state, so the commands stay continuous) in the phase the hand is in (`takeover_phases`)."""

    def __init__(self, emulator: Emulator, target_name: str, seed: int = 0, noise: NoiseConfig | None = None,
                 *, strategy: GraspStrategy | None = None, lookahead: bool = True, retries: int = 0,
                 takeover: bool = False) -> None:
        emulator._check_object(target_name)
        self.em = emulator
        self.target = target_name
        self.noise = noise if noise is not None else NoiseConfig()
        self.rng = np.random.default_rng(seed)
        arm = [j.name for j in ROBOT.joints if j.group == "arm"]
        self.ik = ArmIK(emulator.model, "grasp_site", arm)
        n = self.noise
        self.offset = self.rng.normal(0, 1, 3) * np.array([n.position, n.position, n.position / 2])
        self.yaw_noise = float(self.rng.normal(0, n.yaw)) if n.yaw > 0 else 0.0
        self.phases = [(name, max(4, length + (int(self.rng.integers(-n.timing, n.timing + 1)) if n.timing else 0)))
                       for name, length in PHASES]
        self.t = 0
        self.phase_index = 0
        self.phase_t = 0
        self.retries_left, self.retried = int(retries), 0
        self._arm = ROBOT.arm_slice
        self._hand = ROBOT.hand_slice
        self._max_step = ROBOT.max_speed * ROBOT.control_period
        if takeover:
            self.q_cmd = emulator.last_action()
            self._phase_start_pose = self.ik.site_pose(self.q_cmd[self._arm], emulator.data.qpos)
        else:
            self.q_cmd = emulator.state()
            self._phase_start_pose = emulator.grasp_site_pose()
        if strategy is None:
            strategy = (choose_strategy(emulator, target_name, seed, noise, takeover=takeover) if lookahead
                        else GraspStrategy())
        self.strategy = strategy
        self.plan = plan_grasp(emulator, target_name, self.offset, self.yaw_noise, strategy=strategy)
        self.posture = np.asarray(ROBOT.home)[self._arm]
        # A taken-over hand already closing closes on from where it is, not from the pre-shape.
        self._close_from: np.ndarray | None = None
        if takeover:
            self.phases = takeover_phases(self.plan, self._phase_start_pose[0], emulator.finger_closure())
            if self.phases[0][0] == "close":
                self._close_from = self.q_cmd[self._hand].copy()

    @property
    def done(self) -> bool:
        return self.phase_index >= len(self.phases)

    @property
    def phase(self) -> str:
        return "hold" if self.done else self.phases[self.phase_index][0]

    def act(self, obs_or_state: object = None) -> np.ndarray:
        """Next 13-value target. Reads privileged state from the emulator; the argument is for interface
        compatibility with learned policies and is not needed."""
        if self.done:
            return self.q_cmd.copy()
        name, length = self.phases[self.phase_index]
        s = _smooth((self.phase_t + 1) / length)
        hand_target = self.q_cmd[self._hand]
        if name in ("transfer", "approach", "descend", "reopen"):
            self.plan = plan_grasp(self.em, self.target, self.offset, self.yaw_noise, previous=self.plan,
                                   strategy=self.strategy)
        p0, r0 = self._phase_start_pose
        if name == "transfer":
            pos = p0 + s * (self.plan.hover - p0) + np.array([0.0, 0.0, 0.05 * math.sin(math.pi * s)])
            rot = _slerp_mat(r0, self.plan.rotation, s)
            hand_target = OPEN + s * (self.plan.approach_shape - OPEN)
        elif name == "approach":
            pos, rot = p0 + s * (self.plan.standoff - p0), _slerp_mat(r0, self.plan.rotation, s)
            hand_target = self.plan.approach_shape
        elif name == "descend":
            pos, rot = p0 + s * (self.plan.position - p0), _slerp_mat(r0, self.plan.rotation, s)
            hand_target = self.plan.approach_shape + s * (self.plan.preshape - self.plan.approach_shape)
        elif name == "close":
            pos, rot = self.plan.position, self.plan.rotation
            h0 = self.plan.preshape if self._close_from is None else self._close_from
            hand_target = h0 + s * (CLOSED - h0)
        elif name == "reopen":
            pos, rot = p0 + np.array([0.0, 0.0, REOPEN_RISE * s]), r0
            hand_target = CLOSED + s * (self.plan.approach_shape - CLOSED)
        else:  # lift straight up
            pos, rot = p0 + np.array([0.0, 0.0, LIFT * s]), r0
            hand_target = CLOSED
        ik = self.ik.solve(pos, rot, self.q_cmd[self._arm], qpos=self.em.data.qpos, posture=self.posture,
                           iterations=25)
        arm = ik.q
        if self.noise.action > 0 and name in ("transfer", "approach"):
            arm = arm + self.rng.normal(0, self.noise.action, arm.shape)
        target = np.concatenate([arm, hand_target])
        step = np.clip(target - self.q_cmd, -self._max_step, self._max_step)
        self.q_cmd = np.clip(self.q_cmd + step, ROBOT.lower, ROBOT.upper)
        self._advance()
        return self.q_cmd.copy()

    def _advance(self) -> None:
        self.t += 1
        self.phase_t += 1
        if self.phase_t >= self.phases[self.phase_index][1]:
            if (self.phases[self.phase_index][0] == "close" and self.retries_left > 0
                    and self.em.finger_closure() >= CLOSED_ON_NOTHING):
                self.phases[self.phase_index + 1:self.phase_index + 1] = list(RETRY_PHASES)
                self.retries_left -= 1
                self.retried += 1
            self.phase_index += 1
            self.phase_t = 0
            # The next phase starts from the pose the current one commanded, so motion stays continuous.
            if self.phase_index < len(self.phases) and self.phases[self.phase_index][0] == "lift":
                self._phase_start_pose = (self.plan.position.copy(), self.plan.rotation.copy())
            else:
                self._phase_start_pose = self.ik.site_pose(self.q_cmd[self._arm], self.em.data.qpos)


def choose_strategy(emulator: Emulator, target: str, seed: int = 0, noise: NoiseConfig | None = None,
                    takeover: bool = False) -> GraspStrategy:
    """The first strategy whose grasp, tried in a copy of the world with the same seed and noise, lifts the target
    and holds it for LOOKAHEAD_HOLD_S; the planner's own when none does. Alternatives that come out as a grasp
    already tried (an object with fewer directions than ranks) are skipped."""
    from sim_robot.success import hold_test

    tried: list[tuple[str | None, GraspPlan]] = []
    for strategy in (GraspStrategy(), *_ALTERNATIVES):
        trial = emulator.fork()
        try:
            expert = Expert(trial, target, seed=seed, noise=noise, strategy=strategy, takeover=takeover)
        except ValueError:  # e.g. no side grasp fits the object
            continue
        # A forced kind differs from the same first plan left free: re-planning may switch a free plan's kind
        # (a bag pushed flat becomes a top grasp), never a forced one's.
        p = expert.plan
        if any(k == strategy.kind and t.kind == p.kind and np.allclose(t.rotation, p.rotation, atol=1e-6)
               for k, t in tried):
            continue
        tried.append((strategy.kind, p))
        while not expert.done:
            trial.step(expert.act())
        if hold_test(trial, target, seconds=LOOKAHEAD_HOLD_S)[0]:
            return strategy
    return GraspStrategy()


@dataclass
class EpisodeResult:
    success: bool
    reason: str
    steps: int
    actions: np.ndarray  # (steps, 13)
    states: np.ndarray  # (steps, 13), measured before each action
    grasp_kind: str = ""
    extra: dict = field(default_factory=dict)


def run_episode(
    emulator: Emulator,
    target: str,
    seed: int = 0,
    *,
    noise: NoiseConfig | None = None,
    hold_seconds: float = 20.0,
    reset: bool = True,
    lookahead: bool = True,
) -> EpisodeResult:
    """Scripted grasp of `target`, then the paper's hold test (no rendering)."""
    from sim_robot.success import hold_test

    if reset:
        emulator.reset(seed)
    expert = Expert(emulator, target, seed=seed, noise=noise, lookahead=lookahead)
    actions, states = [], []
    while not expert.done:
        states.append(emulator.state())
        a = expert.act()
        actions.append(a)
        emulator.step(a)
    ok, reason = hold_test(emulator, target, actions[-1], seconds=hold_seconds)
    return EpisodeResult(success=ok, reason=reason, steps=len(actions), actions=np.array(actions),
                         states=np.array(states), grasp_kind=expert.plan.kind,
                         extra={"strategy": expert.strategy})


# ------------------------------------------------------------------------------------------------ placing
# Above the table's right edge, outside the head camera's workspace (DEFAULT_WORKSPACE), as a real workcell's bin
# would be: a dropped object rolls a little, and from (0.3, -0.45) an orange bottle rolled back into the workspace,
# where the completion check rightly saw it still on the table ("grasp the orange bottle" never done).
DROP_ZONE = np.array([0.2, -0.65, 0.25])


def plan_place(emulator: Emulator, steps_move: int = 30, steps_open: int = 8, steps_home: int = 30) -> np.ndarray:
    """Actions (T, 13) from the current state: carry to the drop zone beside the workspace, open, go home."""
    arm_names = [j.name for j in ROBOT.joints if j.group == "arm"]
    ik = ArmIK(emulator.model, "grasp_site", arm_names)
    q = emulator.last_action()
    arm, hand = ROBOT.arm_slice, ROBOT.hand_slice
    p0, r0 = ik.site_pose(q[arm], emulator.data.qpos)
    lifted = p0.copy()
    lifted[2] = max(p0[2], DROP_ZONE[2])
    down = _rot_from_xz(np.array([1.0, 0, 0]), np.array([0, 0, -1.0]))
    out = []
    max_step = ROBOT.max_speed * ROBOT.control_period
    home = np.asarray(ROBOT.home)
    for i in range(steps_move):
        s = _smooth((i + 1) / steps_move)
        pos = p0 + s * (DROP_ZONE - p0) if i > 2 else lifted
        res = ik.solve(pos, _slerp_mat(r0, down, s), q[arm], posture=home[arm], iterations=25)
        nxt = q.copy()
        nxt[arm] = res.q
        q = q + np.clip(nxt - q, -max_step, max_step)
        out.append(q.copy())
    for i in range(steps_open):
        nxt = q.copy()
        nxt[hand] = OPEN
        q = q + np.clip(nxt - q, -max_step, max_step)
        out.append(q.copy())
    for i in range(steps_home):
        q = q + np.clip(home - q, -max_step, max_step)
        out.append(q.copy())
    return np.array(out)


def place(emulator: Emulator) -> None:
    """Execute the place motion in the emulator."""
    for a in plan_place(emulator):
        emulator.step(a)
