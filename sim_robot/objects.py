"""Procedural object families: each shape's parameters become a handful of MuJoCo primitive geoms.

The layout is computed as plain data first (`layout(shape) -> list[Primitive]`, in the object's body frame), so
sizes, bounding boxes and mass shares can be checked without MuJoCo; `add_object` then turns it into a free body
of an `MjSpec`. Primitives only: MuJoCo collides them analytically or with cheap convex routines, no meshes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import lru_cache

import mujoco
import numpy as np

from sim_robot.scene import (
    BagShape,
    BottleShape,
    BoxShape,
    CanShape,
    CapsuleShape,
    CupShape,
    CylinderShape,
    FruitShape,
    SceneObject,
    SphereShape,
    Texture,
    ToyShape,
)

Quat = tuple[float, float, float, float]
_IDENTITY: Quat = (1.0, 0.0, 0.0, 0.0)

# Contact settings shared by all objects. condim 4 adds torsional friction so a pinched object does not spin
# between the fingers; round families get condim 6 (rolling friction) so a nudged ball comes to rest.
TORSIONAL_FRICTION = 0.005
ROLLING_FRICTION = 0.0002
_ROUND_FAMILIES = frozenset({"sphere", "fruit", "capsule"})

OBJECT_PREFIX = "obj/"


@dataclass(frozen=True)
class Primitive:
    kind: str  # "box", "sphere", "cylinder", "capsule", "ellipsoid"
    size: tuple[float, ...]  # MuJoCo half-size convention [m]
    pos: tuple[float, float, float]  # centre in the object frame [m]
    quat: Quat = _IDENTITY
    rgba: tuple[float, float, float, float] | None = None  # None: the object's colour (and texture)
    role: str = "body"

    def rotation(self) -> np.ndarray:
        mat = np.zeros(9)
        mujoco.mju_quat2Mat(mat, np.asarray(self.quat, dtype=np.float64))
        return mat.reshape(3, 3)

    def half_extents(self) -> np.ndarray:
        """Half sizes of this primitive's axis-aligned bounding box [m]."""
        R = self.rotation()
        if self.kind == "sphere":
            return np.full(3, self.size[0])
        if self.kind == "box":
            return np.abs(R) @ np.asarray(self.size)
        if self.kind == "ellipsoid":
            return np.sqrt((R**2) @ np.square(self.size))
        r, half = self.size  # cylinder / capsule along the local z axis
        axis = np.abs(R[:, 2])
        if self.kind == "capsule":
            return axis * half + r
        return axis * half + r * np.sqrt(np.clip(1.0 - axis**2, 0.0, 1.0))

    def volume(self) -> float:
        s = self.size
        if self.kind == "box":
            return 8.0 * s[0] * s[1] * s[2]
        if self.kind == "sphere":
            return 4.0 / 3.0 * math.pi * s[0] ** 3
        if self.kind == "ellipsoid":
            return 4.0 / 3.0 * math.pi * s[0] * s[1] * s[2]
        if self.kind == "cylinder":
            return math.pi * s[0] ** 2 * 2 * s[1]
        return math.pi * s[0] ** 2 * 2 * s[1] + 4.0 / 3.0 * math.pi * s[0] ** 3  # capsule


def _yaw_quat(yaw: float) -> Quat:
    return (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))


# Rotations that lay a cylinder/capsule's z axis along body x or y.
_AXIS_QUAT: dict[str, Quat] = {
    "z": _IDENTITY,
    "x": (math.cos(math.pi / 4), 0.0, math.sin(math.pi / 4), 0.0),
    "y": (math.cos(math.pi / 4), -math.sin(math.pi / 4), 0.0, 0.0),
}


# --- Family layouts, authored with the object's bottom centre at the origin -------------------------------------
def _box(s: BoxShape) -> list[Primitive]:
    lx, ly, lz = s.size
    return [Primitive("box", (lx / 2, ly / 2, lz / 2), (0, 0, lz / 2))]


def _cylinder(s: CylinderShape) -> list[Primitive]:
    return [Primitive("cylinder", (s.radius, s.height / 2), (0, 0, s.height / 2))]


def _bottle(s: BottleShape) -> list[Primitive]:
    body_h = s.height - s.neck_height - s.shoulder_height
    neck_bottom = body_h + 0.5 * s.shoulder_height  # the neck sinks into the shoulder so no seam shows
    neck_half = (s.height - neck_bottom) / 2
    return [
        Primitive("cylinder", (s.radius, body_h / 2), (0, 0, body_h / 2)),
        Primitive("ellipsoid", (s.radius, s.radius, s.shoulder_height), (0, 0, body_h), role="shoulder"),
        Primitive("cylinder", (s.neck_radius, neck_half), (0, 0, neck_bottom + neck_half), rgba=s.cap_color,
                  role="neck"),
    ]  # fmt: skip


def _can(s: CanShape) -> list[Primitive]:
    bottom, top = min(0.006, s.height * 0.08), min(0.008, s.height * 0.1)
    body_h = s.height - bottom - top
    return [
        Primitive("cylinder", (0.93 * s.radius, bottom / 2), (0, 0, bottom / 2), rgba=s.rim_color, role="bottom"),
        Primitive("cylinder", (s.radius, body_h / 2), (0, 0, bottom + body_h / 2)),
        Primitive("cylinder", (0.9 * s.radius, top / 2), (0, 0, s.height - top / 2), rgba=s.rim_color, role="lid"),
    ]


def _sphere(s: SphereShape) -> list[Primitive]:
    return [Primitive("sphere", (s.radius,), (0, 0, s.radius))]


def _fruit(s: FruitShape) -> list[Primitive]:
    rx, ry, rz = s.radii
    parts = [Primitive("ellipsoid", (rx, ry, rz), (0, 0, rz))]
    if s.stem_length > 0:
        stem_r = 0.0025
        sunk = 0.3 * s.stem_length  # the stem's foot sits in the fruit's dimple
        half = (s.stem_length + sunk) / 2
        parts.append(
            Primitive("cylinder", (stem_r, half), (0, 0, 2 * rz - sunk + half), rgba=s.stem_color, role="stem")
        )
    return parts


def _capsule(s: CapsuleShape) -> list[Primitive]:
    half = s.length / 2 - s.radius
    return [Primitive("capsule", (s.radius, half), (0, 0, s.radius), quat=_AXIS_QUAT["x"])]


def _cup(s: CupShape) -> list[Primitive]:
    n, R, t = s.segments, s.radius, s.wall_thickness
    # Each wall box spans the chord of the outer circle so neighbours overlap on the inside: no gaps to leak.
    half_w = R * math.tan(math.pi / n)
    centre_r = R - t / 2
    parts = [
        Primitive("cylinder", (R - t + 1e-4, s.base_thickness / 2), (0, 0, s.base_thickness / 2), role="base"),
    ]
    for k in range(n):
        theta = 2 * math.pi * k / n
        parts.append(
            Primitive(
                "box",
                (t / 2, half_w, s.height / 2),
                (centre_r * math.cos(theta), centre_r * math.sin(theta), s.height / 2),
                quat=_yaw_quat(theta),
                role=f"wall{k}",
            )
        )
    if s.handle:
        reach = min(0.025, 0.6 * R)  # how far the handle stands off the wall [m]
        bar = 0.004
        h0, h1 = 0.25 * s.height, 0.8 * s.height
        parts += [
            Primitive("box", (bar, bar, (h1 - h0) / 2 + bar), (R + reach - bar, 0, (h0 + h1) / 2), role="handle"),
            Primitive("box", (reach / 2, bar, bar), (R + reach / 2 - bar, 0, h0), role="handle_low"),
            Primitive("box", (reach / 2, bar, bar), (R + reach / 2 - bar, 0, h1), role="handle_high"),
        ]
    return parts


def _bag(s: BagShape) -> list[Primitive]:
    lx, ly, lz = s.size
    seal = lx * s.seal_fraction
    body = lx - 2 * seal
    parts = [Primitive("box", (body / 2, ly / 2, lz / 2), (0, 0, lz / 2))]
    if seal > 0:
        seal_t = max(0.003, 0.2 * lz)  # crimped seals are thin and float at mid-height, as on a real bag
        for sign, end in ((-1, "back"), (1, "front")):
            parts.append(
                Primitive("box", (seal / 2 + 1e-4, ly / 2, seal_t / 2), (sign * (body / 2 + seal / 2), 0, lz / 2),
                          role=f"seal_{end}")
            )  # fmt: skip
    return parts


def _toy(s: ToyShape) -> list[Primitive]:
    out = []
    for i, p in enumerate(s.parts):
        quat = _AXIS_QUAT[p.axis] if p.type in ("cylinder", "capsule") else _IDENTITY
        out.append(Primitive(p.type, tuple(p.size), tuple(p.pos), quat=quat, rgba=p.color, role=f"part{i}"))
    return out


_LAYOUTS = {
    "box": _box,
    "cylinder": _cylinder,
    "bottle": _bottle,
    "can": _can,
    "sphere": _sphere,
    "fruit": _fruit,
    "capsule": _capsule,
    "cup": _cup,
    "bag": _bag,
    "toy": _toy,
}


def _bounds(parts: list[Primitive]) -> tuple[np.ndarray, np.ndarray]:
    lo = np.min([np.asarray(p.pos) - p.half_extents() for p in parts], axis=0)
    hi = np.max([np.asarray(p.pos) + p.half_extents() for p in parts], axis=0)
    return lo, hi


@lru_cache(maxsize=4096)
def _cached(shape) -> tuple[tuple[Primitive, ...], tuple[float, float, float]]:
    parts = _LAYOUTS[shape.family](shape)
    lo, hi = _bounds(parts)
    centre = (lo + hi) / 2
    # Recentre so the body frame origin is the bounding-box centre (the scene format's convention).
    moved = tuple(replace(p, pos=tuple(float(v) for v in np.asarray(p.pos) - centre)) for p in parts)
    return moved, tuple(float(v) for v in (hi - lo) / 2)


def layout(shape) -> list[Primitive]:
    """The shape's primitives in the object's body frame (origin at the bounding-box centre)."""
    return list(_cached(shape)[0])


def half_extents(shape) -> tuple[float, float, float]:
    """Axis-aligned half sizes of the shape in its body frame [m]."""
    return _cached(shape)[1]


def mass_shares(parts: list[Primitive], total: float) -> list[float]:
    """Split `total` [kg] over the parts by volume, so the centre of mass follows the geometry."""
    vols = np.array([p.volume() for p in parts])
    return list(total * vols / vols.sum())


# --- Textures ---------------------------------------------------------------------------------------------------
_TEX_PX = 64


def _texture_image(texture: Texture, rgba) -> np.ndarray:
    """One period of the pattern as a 64×64 RGB image; the material repeats it every `texture.period` metres."""
    c1 = np.asarray(rgba[:3])
    c2 = np.asarray(texture.color2[:3])
    u = (np.arange(_TEX_PX) + 0.5) / _TEX_PX
    U, V = np.meshgrid(u, u)
    if texture.pattern == "checker":
        w = ((U < 0.5) ^ (V < 0.5)).astype(float)
    elif texture.pattern == "stripes":
        w = (U < 0.5).astype(float)
    elif texture.pattern == "dots":
        w = ((U - 0.5) ** 2 + (V - 0.5) ** 2 < 0.3**2).astype(float)
    else:  # gradient: a smooth ramp there and back so the repeat has no seam
        w = 1.0 - np.abs(2.0 * U - 1.0)
    img = c1 * (1.0 - w[..., None]) + c2 * w[..., None]
    return (np.clip(img, 0, 1) * 255).round().astype(np.uint8)


def _add_material(spec: mujoco.MjSpec, obj: SceneObject) -> str:
    name = f"{OBJECT_PREFIX}{obj.name}"
    tex = obj.texture
    assert tex is not None
    img = _texture_image(tex, obj.color)
    # A cube texture wraps every primitive (sphere, cylinder, box) without the stretching a 2D one shows.
    t = spec.add_texture(name=name, type=mujoco.mjtTexture.mjTEXTURE_CUBE, width=_TEX_PX, height=_TEX_PX,
                         nchannel=3)  # fmt: skip
    t.data = img.tobytes()  # one face; MuJoCo repeats it on all six
    mat = spec.add_material(name=name, texuniform=True, texrepeat=[1 / tex.period, 1 / tex.period],
                            rgba=[1, 1, 1, obj.color[3]])  # fmt: skip
    textures = list(mat.textures)
    textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = name
    mat.textures = textures
    return name


# --- Assembly ---------------------------------------------------------------------------------------------------
def body_name(obj_name: str) -> str:
    return f"{OBJECT_PREFIX}{obj_name}"


def add_object(spec: mujoco.MjSpec, obj: SceneObject, parent: mujoco.MjsBody | None = None) -> mujoco.MjsBody:
    """Add `obj` as a free body named f"obj/{name}", resting on the table (z = 0) at its pose."""
    parent = spec.worldbody if parent is None else parent
    parts = layout(obj.shape)
    hz = half_extents(obj.shape)[2]
    body = parent.add_body(
        name=body_name(obj.name), pos=[obj.pose.x, obj.pose.y, hz], quat=list(_yaw_quat(obj.pose.yaw))
    )
    body.add_freejoint(name=f"{body_name(obj.name)}/free")
    material = _add_material(spec, obj) if obj.texture is not None else None
    round_family = obj.shape.family in _ROUND_FAMILIES
    for part, mass in zip(parts, mass_shares(parts, obj.mass), strict=True):
        geom = body.add_geom(
            name=f"{body_name(obj.name)}/{part.role}",
            type=getattr(mujoco.mjtGeom, f"mjGEOM_{part.kind.upper()}"),
            size=list(part.size) + [0.0] * (3 - len(part.size)),
            pos=list(part.pos),
            quat=list(part.quat),
            mass=float(mass),
            condim=6 if round_family else 4,
            friction=[obj.friction, TORSIONAL_FRICTION, ROLLING_FRICTION],
        )
        if part.rgba is not None:
            geom.rgba = list(part.rgba)
        elif material is not None:
            geom.material = material
        else:
            geom.rgba = list(obj.color)
    return body
