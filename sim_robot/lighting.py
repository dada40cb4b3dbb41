"""Lighting presets: white (training) and the paper's unseen disco, lamp and dark conditions.

A preset owns all the light in the scene: its light sources and the renderer's headlight. `disco` is animated:
`animate` moves its spots and shifts their colours with simulated time, so it must run every control step.
"""

from __future__ import annotations

import colorsys
import math
from dataclasses import dataclass

import mujoco
import numpy as np

from sim_robot.scene_errors import unknown_name

Vec3 = tuple[float, float, float]

LIGHT_PREFIX = "light/"  # scene lights are named f"light/{preset}/{index}"

# Centre of the object workspace on the table, the point every preset aims at [m].
_AIM: Vec3 = (0.5, 0.0, 0.0)


@dataclass(frozen=True)
class LightSource:
    pos: Vec3  # [m], world frame
    dir: Vec3  # unit-free direction the light points along
    diffuse: Vec3
    specular: Vec3 = (0.2, 0.2, 0.2)
    ambient: Vec3 = (0.0, 0.0, 0.0)
    directional: bool = False
    cutoff: float = 60.0  # spot half-angle [deg]
    exponent: float = 2.0
    attenuation: Vec3 = (1.0, 0.0, 0.0)
    # Shadow maps triple the render time of a 640×480 frame on CPU (DESIGN §7); off everywhere.
    castshadow: bool = False


@dataclass(frozen=True)
class Lighting:
    name: str
    description: str
    seen: bool
    sources: tuple[LightSource, ...]
    headlight_ambient: Vec3
    headlight_diffuse: Vec3
    animated: bool = False


def _towards(pos: Vec3, target: Vec3 = _AIM) -> Vec3:
    d = np.subtract(target, pos)
    return tuple(float(v) for v in d / np.linalg.norm(d))


_DISCO_COUNT = 3
_DISCO_HEIGHT = 1.1  # [m]
_DISCO_RADIUS = 0.3  # radius of the circle the spots travel [m]
_DISCO_SPEED = 1.2  # [rad/s] of travel around the circle
_DISCO_HUE_HZ = 0.35  # full colour-wheel turns per second
_DISCO_SWEEP = 0.12  # radius of the circle each spot's aim point sweeps on the table [m]


def _disco_state(index: int, t: float) -> tuple[Vec3, Vec3, Vec3]:
    """Position, direction and colour of disco spot `index` at simulated time t [s]."""
    phase = 2 * math.pi * index / _DISCO_COUNT
    ang = _DISCO_SPEED * t + phase
    pos = (_AIM[0] + _DISCO_RADIUS * math.cos(ang), _AIM[1] + _DISCO_RADIUS * math.sin(ang), _DISCO_HEIGHT)
    aim_ang = -2.3 * _DISCO_SPEED * t + phase  # the beam sweeps against the travel so spots cross the table
    aim = (_AIM[0] + _DISCO_SWEEP * math.cos(aim_ang), _AIM[1] + _DISCO_SWEEP * math.sin(aim_ang), 0.0)
    hue = (_DISCO_HUE_HZ * t + index / _DISCO_COUNT) % 1.0
    colour = tuple(0.9 * c for c in colorsys.hsv_to_rgb(hue, 1.0, 1.0))
    return pos, _towards(pos, aim), colour


def _disco_sources() -> tuple[LightSource, ...]:
    out = []
    for i in range(_DISCO_COUNT):
        pos, direction, colour = _disco_state(i, 0.0)
        out.append(LightSource(pos, direction, colour, specular=(0.3, 0.3, 0.3), cutoff=22.0, exponent=8.0))
    return tuple(out)


LIGHTINGS: dict[str, Lighting] = {
    p.name: p
    for p in (
        Lighting(
            "white",
            "even white ceiling light (the training lighting)",
            True,
            (
                LightSource((0.5, 0.0, 2.0), (0.0, 0.0, -1.0), (0.55, 0.55, 0.55), directional=True),
                LightSource((-0.3, 0.4, 1.6), _towards((-0.3, 0.4, 1.6)), (0.3, 0.3, 0.3), cutoff=70.0),
            ),
            headlight_ambient=(0.3, 0.3, 0.3),
            headlight_diffuse=(0.2, 0.2, 0.2),
        ),
        Lighting(
            "disco",
            "dim room with three moving, colour-cycling spots",
            False,
            _disco_sources(),
            headlight_ambient=(0.08, 0.08, 0.1),
            headlight_diffuse=(0.05, 0.05, 0.05),
            animated=True,
        ),
        Lighting(
            "lamp",
            "dark room lit by a warm desk lamp from the left",
            False,
            (
                LightSource(
                    (0.55, 0.45, 0.55),
                    _towards((0.55, 0.45, 0.55)),
                    (1.0, 0.72, 0.4),
                    specular=(0.3, 0.25, 0.2),
                    cutoff=45.0,
                    exponent=3.0,
                    attenuation=(0.6, 0.5, 0.0),
                ),
            ),
            headlight_ambient=(0.07, 0.06, 0.05),
            headlight_diffuse=(0.03, 0.03, 0.03),
        ),
        Lighting(
            "dark",
            "dim, cool light; the scene is barely lit",
            False,
            (LightSource((0.5, 0.0, 2.0), (0.0, 0.0, -1.0), (0.12, 0.12, 0.15), directional=True),),
            headlight_ambient=(0.06, 0.06, 0.07),
            headlight_diffuse=(0.02, 0.02, 0.02),
        ),
    )
}
LIGHTING_NAMES: tuple[str, ...] = tuple(LIGHTINGS)
TRAIN_LIGHTING = "white"
UNSEEN_LIGHTINGS: tuple[str, ...] = tuple(n for n, p in LIGHTINGS.items() if not p.seen)


def get_lighting(name: str) -> Lighting:
    try:
        return LIGHTINGS[name]
    except KeyError:
        raise unknown_name("lighting", name, LIGHTING_NAMES) from None


def light_name(preset: str, index: int) -> str:
    return f"{LIGHT_PREFIX}{preset}/{index}"


def add_lights(spec: mujoco.MjSpec, name: str) -> None:
    """Add preset `name`'s lights to the world body and set the headlight.

    Lights the base spec already has are switched off: the preset owns the scene's light, otherwise `dark`
    would not be dark.
    """
    preset = get_lighting(name)
    for light in spec.lights:
        if not light.name.startswith(LIGHT_PREFIX):
            light.active = False
    for i, src in enumerate(preset.sources):
        spec.worldbody.add_light(
            name=light_name(name, i),
            type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL if src.directional else mujoco.mjtLightType.mjLIGHT_SPOT,
            pos=list(src.pos),
            dir=list(src.dir),
            diffuse=list(src.diffuse),
            specular=list(src.specular),
            ambient=list(src.ambient),
            cutoff=src.cutoff,
            exponent=src.exponent,
            attenuation=list(src.attenuation),
            castshadow=src.castshadow,
        )
    head = spec.visual.headlight
    head.active = 1
    head.ambient = list(preset.headlight_ambient)
    head.diffuse = list(preset.headlight_diffuse)
    head.specular = [0.0, 0.0, 0.0]


def animate(model: mujoco.MjModel, data: mujoco.MjData, name: str) -> None:
    """Update animated preset `name` for data.time; a no-op for static presets."""
    preset = get_lighting(name)
    if not preset.animated:
        return
    for i in range(len(preset.sources)):
        lid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_LIGHT, light_name(name, i))
        if lid < 0:
            continue  # the scene was not populated with this preset; nothing to animate
        pos, direction, colour = _disco_state(i, float(data.time))
        model.light_pos[lid] = pos
        model.light_dir[lid] = direction
        model.light_diffuse[lid] = colour
        # World-body lights: also write the derived world pose so a render before the next mj_step sees it.
        data.light_xpos[lid] = pos
        data.light_xdir[lid] = direction
