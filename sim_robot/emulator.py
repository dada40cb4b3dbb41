"""The emulator: one scene in MuJoCo behind a plain Python API (numpy in, numpy out).

One `step` is one control period (1/20 s) of position targets for the 13 spec joints. Rendering happens only
when asked, with one lazily created `mujoco.Renderer` per image size, so physics-only loops (holding checks,
demonstration rollouts without images) stay fast.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Any, Mapping

import mujoco
import numpy as np

from sim_robot import scene_builder
from sim_robot.backgrounds import TABLE_GEOM
from sim_robot.scene import TABLE_X, TABLE_Y  # table top extent; an object outside it has left the table
from sim_robot.spec import ROBOT
from sim_robot.world import build_model, camera_sizes_for

_ON_TABLE_TOL = 0.004  # [m] a resting object's lowest point sits within this of the table surface
HAND_PARTS = ("palm", "thumb", "index", "middle", "ring", "little")
_FINGERS = slice(ROBOT.joint_names.index("index"), ROBOT.dof)
_FINGERS_LOWER, _FINGERS_RANGE = ROBOT.lower[_FINGERS], ROBOT.upper[_FINGERS] - ROBOT.lower[_FINGERS]


@dataclass(frozen=True)
class Observation:
    head_rgb: np.ndarray  # uint8 H x W x 3
    wrist_rgb: np.ndarray  # uint8 H x W x 3
    state: np.ndarray  # float64 (13,)
    time: float  # simulated time [s]


@dataclass(frozen=True)
class ObjectTruth:
    position: np.ndarray  # (3,) body origin in the world [m]
    bottom_height: float  # lowest point above the table surface [m]
    on_table: bool
    in_hand: bool
    left_table: bool


class Emulator:
    def __init__(
        self,
        scene: Any,
        *,
        camera_sizes: Mapping[str, tuple[int, int]] | None = None,
        seed: int = 0,
    ) -> None:
        self._camera_sizes_arg = dict(camera_sizes or {})
        self.camera_sizes = camera_sizes_for(camera_sizes)
        self._seed = seed
        self.load_scene(scene)

    # ----------------------------------------------------------------------------------------------- setup
    def load_scene(self, scene: Any) -> None:
        """Rebuild the model for a new scene and reset to it."""
        self.scene = scene
        self.model = build_model(scene, self._camera_sizes_arg)
        self.data = mujoco.MjData(self.model)
        self._renderers: dict[tuple[int, int], mujoco.Renderer] = {}
        self._index_model()
        self.reset(self._seed)

    def _index_model(self) -> None:
        m = self.model
        names = ROBOT.joint_names
        self._qadr = np.array([m.jnt_qposadr[m.joint(n).id] for n in names])
        self._dadr = np.array([m.jnt_dofadr[m.joint(n).id] for n in names])
        self._act = np.array([m.actuator(n).id for n in names])
        self._ctrl_lo = m.actuator_ctrlrange[self._act, 0].copy()
        self._ctrl_hi = m.actuator_ctrlrange[self._act, 1].copy()
        self._substeps = max(1, int(round(ROBOT.control_period / m.opt.timestep)))
        self.table_geom = m.geom("table_top").id
        self.grasp_site = m.site("grasp_site").id

        # Objects: free bodies named obj/<name>, in scene order (their index is the segmentation label).
        self.object_names: list[str] = [o.name for o in (self.scene.objects if self.scene is not None else [])]
        self._obj_body = {}
        self._obj_qadr = {}
        self._obj_dadr = {}
        self._geom_obj = np.full(m.ngeom, -1, dtype=np.int32)
        self._table_geom = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, TABLE_GEOM)
        root_of = _root_below_world(m)
        for i, name in enumerate(self.object_names):
            bid = m.body(f"obj/{name}").id
            jnt = m.body_jntadr[bid]
            if jnt < 0 or m.jnt_type[jnt] != mujoco.mjtJoint.mjJNT_FREE:
                raise ValueError(f"object {name!r}: body obj/{name} has no free joint")
            self._obj_body[name] = bid
            self._obj_qadr[name] = m.jnt_qposadr[jnt]
            self._obj_dadr[name] = m.jnt_dofadr[jnt]
            self._geom_obj[root_of[m.geom_bodyid] == bid] = i

        # Hand parts for the in-hand test: every hand geom maps to the finger (or palm) it belongs to.
        self._geom_part = np.full(m.ngeom, -1, dtype=np.int32)
        hand = m.body("hand").id
        for g in range(m.ngeom):
            b = m.geom_bodyid[g]
            if not _is_descendant(m, b, hand):
                continue
            bname = m.body(b).name
            part = next((p for p in HAND_PARTS[1:] if bname.startswith(p)), "palm")
            self._geom_part[g] = HAND_PARTS.index(part)
        self._robot_geom = np.array([_is_descendant(m, m.geom_bodyid[g], m.body("base").id)
                                     for g in range(m.ngeom)])

    def reset(self, seed: int | None = None) -> None:
        """Robot at home with open hand, objects at their scene poses, time zero."""
        if seed is not None:
            self._seed = seed
        self.rng = np.random.default_rng(self._seed)
        mujoco.mj_resetData(self.model, self.data)
        home = np.asarray(ROBOT.home, dtype=np.float64)
        self.data.qpos[self._qadr] = home
        self.data.ctrl[self._act] = home
        self._apply_couplings()
        mujoco.mj_forward(self.model, self.data)
        scene_builder.animate_lighting(self.model, self.data, self.scene)

    def reset_robot(self, seed: int | None = None) -> None:
        """Robot at home with open hand; objects stay where they are (at rest); time goes on."""
        poses = {name: self.object_pose(name) for name in self.object_names}
        now = self.data.time
        self.reset(seed)
        self.data.time = now
        for name, (pos, quat) in poses.items():
            self.set_object_pose(name, pos, quat)
        scene_builder.animate_lighting(self.model, self.data, self.scene)

    def _apply_couplings(self) -> None:
        # Start the coupled distal joints where the equality constraints want them, so reset is at rest.
        m, d = self.model, self.data
        for e in range(m.neq):
            if m.eq_type[e] != mujoco.mjtEq.mjEQ_JOINT:
                continue
            j1, j2 = m.eq_obj1id[e], m.eq_obj2id[e]
            c = m.eq_data[e, :5]
            x = d.qpos[m.jnt_qposadr[j2]]
            d.qpos[m.jnt_qposadr[j1]] = c[0] + c[1] * x + c[2] * x**2 + c[3] * x**3 + c[4] * x**4

    # ---------------------------------------------------------------------------------------------- control
    @property
    def sim_time(self) -> float:
        return float(self.data.time)

    @property
    def home(self) -> np.ndarray:
        return np.asarray(ROBOT.home, dtype=np.float64).copy()

    def step(self, action: np.ndarray) -> None:
        """Hold the 13 joint targets for one control period (targets are clipped to the joint limits)."""
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (ROBOT.dof,):
            raise ValueError(f"action must have {ROBOT.dof} values {ROBOT.joint_names}, got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action has non-finite values: {a}")
        self.data.ctrl[self._act] = np.clip(a, self._ctrl_lo, self._ctrl_hi)
        mujoco.mj_step(self.model, self.data, nstep=self._substeps)
        scene_builder.animate_lighting(self.model, self.data, self.scene)

    def state(self) -> np.ndarray:
        """The 13 measured joint values in spec order."""
        return self.data.qpos[self._qadr].astype(np.float64, copy=True)

    def finger_closure(self) -> float:
        """How far the four fingers (index … little) are closed, 0 (open) … 1 (at their limits), on average.
        A hand closed on an object stops short of 1; near 1 it closed on nothing (`spec.CLOSED_ON_NOTHING`)."""
        fingers = self.data.qpos[self._qadr][_FINGERS]
        return float(np.mean((fingers - _FINGERS_LOWER) / _FINGERS_RANGE))

    def joint_velocities(self) -> np.ndarray:
        return self.data.qvel[self._dadr].astype(np.float64, copy=True)

    def last_action(self) -> np.ndarray:
        return self.data.ctrl[self._act].astype(np.float64, copy=True)

    def drop_from_hand(self, duration: float = 0.5) -> None:
        """Disturbance: open the hand for `duration` s (arm targets kept) so a held object falls."""
        target = self.last_action()
        target[ROBOT.hand_slice] = ROBOT.lower[ROBOT.hand_slice]
        for _ in range(max(1, int(round(duration / ROBOT.control_period)))):
            self.step(target)

    # ---------------------------------------------------------------------------------------------- objects
    def _check_object(self, name: str) -> None:
        if name not in self._obj_body:
            raise KeyError(f"unknown object {name!r}; available: {self.object_names}")

    def object_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(position (3,), quaternion wxyz (4,)) of the object's body in the world."""
        self._check_object(name)
        q = self.data.qpos[self._obj_qadr[name]: self._obj_qadr[name] + 7]
        return q[:3].copy(), q[3:].copy()

    def set_object_pose(self, name: str, pos: np.ndarray, quat: np.ndarray | None = None) -> None:
        """Disturbance: move an object (at rest) to a new pose."""
        self._check_object(name)
        a = self._obj_qadr[name]
        self.data.qpos[a: a + 3] = np.asarray(pos, dtype=np.float64)
        if quat is not None:
            q = np.asarray(quat, dtype=np.float64)
            self.data.qpos[a + 3: a + 7] = q / np.linalg.norm(q)
        self.data.qvel[self._obj_dadr[name]: self._obj_dadr[name] + 6] = 0.0
        mujoco.mj_forward(self.model, self.data)

    def object_geoms(self, name: str) -> np.ndarray:
        self._check_object(name)
        return np.flatnonzero(self._geom_obj == self.object_names.index(name))

    def object_extents(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """World-axis-aligned bounding box (low corner, high corner) of the object's geoms now."""
        m, d = self.model, self.data
        mujoco.mj_kinematics(m, d)
        lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
        for g in self.object_geoms(name):
            rot = d.geom_xmat[g].reshape(3, 3)
            centre = d.geom_xpos[g] + rot @ m.geom_aabb[g, :3]
            half = _tight_half_extents(int(m.geom_type[g]), m.geom_size[g], rot)
            if half is None:  # other geom types: the rotated local box (an over-estimate)
                half = np.abs(rot) @ m.geom_aabb[g, 3:]
            lo, hi = np.minimum(lo, centre - half), np.maximum(hi, centre + half)
        return lo, hi

    def highest_object_top(self) -> float:
        """Height of the highest point of any object [m] (0 without objects)."""
        return max([self.object_extents(n)[1][2] for n in self.object_names] or [0.0])

    def object_half_extents(self, name: str) -> np.ndarray:
        """Half sizes (hx, hy, hz) of the object's bounding box in its own body frame [m]."""
        m = self.model
        lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
        for g in self.object_geoms(name):
            rot = np.empty(9)
            mujoco.mju_quat2Mat(rot, m.geom_quat[g])
            rot = rot.reshape(3, 3)
            centre = m.geom_pos[g] + rot @ m.geom_aabb[g, :3]
            half = np.abs(rot) @ m.geom_aabb[g, 3:]
            lo, hi = np.minimum(lo, centre - half), np.maximum(hi, centre + half)
        return (hi - lo) / 2

    def contacts(self) -> np.ndarray:
        """(ncon, 2) geom ids of the active contacts."""
        n = self.data.ncon
        return self.data.contact.geom[:n].copy() if n else np.zeros((0, 2), dtype=np.int32)

    def ground_truth(self) -> dict[str, ObjectTruth]:
        """Privileged per-object facts for success detection and evaluation."""
        pairs = self.contacts()
        out: dict[str, ObjectTruth] = {}
        for i, name in enumerate(self.object_names):
            lo, hi = self.object_extents(name)
            pos, _ = self.object_pose(name)
            mine = (self._geom_obj[pairs] == i) if len(pairs) else np.zeros((0, 2), bool)
            touching = np.concatenate([pairs[mine[:, 0], 1], pairs[mine[:, 1], 0]]) if len(pairs) else pairs
            parts = {int(p) for p in self._geom_part[touching] if p >= 0}
            on_table_contact = bool(np.any(touching == self.table_geom))
            inside = TABLE_X[0] <= pos[0] <= TABLE_X[1] and TABLE_Y[0] <= pos[1] <= TABLE_Y[1]
            in_hand = (len(parts) >= 2 and HAND_PARTS.index("thumb") in parts and not on_table_contact)
            out[name] = ObjectTruth(
                position=pos,
                bottom_height=float(lo[2]),
                on_table=bool(inside and (on_table_contact or lo[2] < _ON_TABLE_TOL)),
                in_hand=in_hand,
                left_table=bool(not inside or lo[2] < -0.05),
            )
        return out

    def hand_touching(self, name: str) -> set[str]:
        """Names of the hand parts in contact with the object."""
        self._check_object(name)
        i = self.object_names.index(name)
        pairs = self.contacts()
        parts: set[str] = set()
        for a, b in pairs:
            for g_obj, g_other in ((a, b), (b, a)):
                if self._geom_obj[g_obj] == i and self._geom_part[g_other] >= 0:
                    parts.add(HAND_PARTS[self._geom_part[g_other]])
        return parts

    def grasp_site_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """(position (3,), rotation matrix (3, 3)) of the palm's grasp site."""
        mujoco.mj_kinematics(self.model, self.data)
        return (self.data.site_xpos[self.grasp_site].copy(),
                self.data.site_xmat[self.grasp_site].reshape(3, 3).copy())

    # -------------------------------------------------------------------------------------------- rendering
    def _renderer(self, camera: str) -> mujoco.Renderer:
        if camera not in self.camera_sizes:
            raise KeyError(f"unknown camera {camera!r}; available: {sorted(self.camera_sizes)}")
        w, h = self.camera_sizes[camera]
        r = self._renderers.get((w, h))
        if r is None:
            r = mujoco.Renderer(self.model, height=h, width=w)
            self._renderers[(w, h)] = r
        return r

    def render(self, camera: str, kind: str = "rgb") -> np.ndarray:
        """rgb: uint8 HxWx3; depth: float32 HxW metres; segmentation: int32 HxW object index, -1 elsewhere."""
        r = self._renderer(camera)
        if kind == "rgb":
            r.update_scene(self.data, camera=camera)
            return r.render().copy()
        if kind == "depth":
            r.enable_depth_rendering()
            try:
                r.update_scene(self.data, camera=camera)
                return r.render().astype(np.float32, copy=True)
            finally:
                r.disable_depth_rendering()
        if kind == "segmentation":
            geom = self._segment_geoms(camera)
            return np.where(geom >= 0, self._geom_obj[geom], -1).astype(np.int32, copy=False)
        raise ValueError(f"unknown render kind {kind!r}; use 'rgb', 'depth' or 'segmentation'")

    def _segment_geoms(self, camera: str) -> np.ndarray:
        """int32 HxW: the geom id seen at each pixel, -1 where no geom is (background).

        One flat-coloured pass in which MuJoCo paints every geom with the colour code of its scene index
        (mjRND_SEGMENT + mjRND_IDCOLOR), read as plain RGB: the same pass and decoding as mujoco.Renderer's
        segmentation mode, without its per-pixel (object id, type) pairs that cost as much as the pass itself."""
        r = self._renderer(camera)
        r.update_scene(self.data, camera=camera)
        flags = r.scene.flags
        seg_flags = (mujoco.mjtRndFlag.mjRND_SEGMENT, mujoco.mjtRndFlag.mjRND_IDCOLOR)
        for f in seg_flags:
            flags[f] = True
        try:
            rgb = r.render()
        finally:
            for f in seg_flags:
                flags[f] = False
        rgb = rgb.astype(np.int32)
        code = rgb[..., 0] | (rgb[..., 1] << 8) | (rgb[..., 2] << 16)
        scn = r.scene
        # Colour code = scene index + 1 (0: background); map it to the model's geom id.
        lut = np.full(scn.ngeom + 1, -1, dtype=np.int32)
        for g in scn.geoms[: scn.ngeom]:
            if g.segid >= 0 and g.objtype == mujoco.mjtObj.mjOBJ_GEOM:
                lut[g.segid + 1] = g.objid
        return lut[code]

    def object_mask(self, name: str, camera: str = "head") -> np.ndarray:
        """bool HxW: where the object is visible in the camera (occlusions included)."""
        self._check_object(name)
        geom = self._segment_geoms(camera)
        return (geom >= 0) & (self._geom_obj[geom] == self.object_names.index(name))

    def robot_mask(self, camera: str = "head") -> np.ndarray:
        """bool HxW: where the robot's own arm and hand are seen in the camera (what a real robot renders from its
        kinematic model and joint states to tell itself apart from the scene)."""
        geom = self._segment_geoms(camera)
        return (geom >= 0) & self._robot_geom[np.maximum(geom, 0)]

    def table_mask(self, camera: str = "head") -> np.ndarray:
        """bool HxW: where the table top is seen in the camera (what an augmentation may lay another cover on)."""
        return self._segment_geoms(camera) == self._table_geom

    def observe(self) -> Observation:
        return Observation(
            head_rgb=self.render("head"), wrist_rgb=self.render("wrist"), state=self.state(), time=self.sim_time
        )

    def fork(self) -> "Emulator":
        """A private copy of the world as it is now, to try things in: stepping, moving or rendering it leaves
        this one untouched (the model is copied too, since animated lighting writes into it)."""
        twin = object.__new__(Emulator)
        twin.__dict__.update(self.__dict__)
        twin.model = copy.copy(self.model)
        twin.data = copy.copy(self.data)
        twin.rng = copy.deepcopy(self.rng)
        twin._renderers = {}
        return twin

    def close(self) -> None:
        for r in self._renderers.values():
            r.close()
        self._renderers.clear()

    def __enter__(self) -> "Emulator":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _tight_half_extents(geom_type: int, size: np.ndarray, rot: np.ndarray) -> np.ndarray | None:
    """World-axis half extents of a rotated primitive (exact, unlike rotating its local bounding box: a rolled
    ball's box corners would put its "bottom" up to 0.7 r below the table)."""
    t = mujoco.mjtGeom
    if geom_type == t.mjGEOM_SPHERE:
        return np.full(3, size[0])
    if geom_type == t.mjGEOM_BOX:
        return np.abs(rot) @ size
    if geom_type == t.mjGEOM_ELLIPSOID:
        return np.sqrt((rot**2) @ np.square(size))
    axis = np.abs(rot[:, 2])
    if geom_type == t.mjGEOM_CAPSULE:
        return axis * size[1] + size[0]
    if geom_type == t.mjGEOM_CYLINDER:
        return axis * size[1] + size[0] * np.sqrt(np.clip(1.0 - axis**2, 0.0, 1.0))
    return None


def _is_descendant(m: mujoco.MjModel, body: int, ancestor: int) -> bool:
    while body > 0:
        if body == ancestor:
            return True
        body = m.body_parentid[body]
    return ancestor == 0


def _root_below_world(m: mujoco.MjModel) -> np.ndarray:
    # For each body, the top-most ancestor under the world body (objects may have child bodies).
    root = np.arange(m.nbody)
    for b in range(1, m.nbody):
        while m.body_parentid[root[b]] != 0:
            root[b] = m.body_parentid[root[b]]
    return root
