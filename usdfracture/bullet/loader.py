"""A general UsdPhysics -> PyBullet loader, driven by what OpenUSD's physics parser reads.

Everything is converted to SI inside PyBullet (metres, kilograms, seconds) and back to stage units
outside. Each rigid body becomes one PyBullet body whose base frame is its centre of mass with the
principal axes, so the inertia is exactly the stage's (``changeDynamics(localInertiaDiagonal=...)``)
and not PyBullet's bounding-box guess for hulls. Convex hulls are shrunk inward by the collision
margin, which PyBullet adds outside every hull: touching shards then start exactly touching instead
of 2 margins interpenetrated (``shapes.build_shape``). A ``convexDecomposition`` collider becomes a
compound of convex hulls (``colliders``). Materials combine as PhysX combines them (``materials``).
Fixed joints are simulated as intact pieces (``cluster``, the default) or as PyBullet constraints
(``joints``).

    with load("asset.usdc") as scene:
        scene.step()
"""
from __future__ import annotations

import math
import os
import warnings
from dataclasses import dataclass, field

import numpy as np

from ..geometry import rotations
from ..errors import InputError
from .colliders import body_colliders
from .materials import DEFAULT_MATERIAL, FrictionSwitch, Material, MaterialValues, material_values, read_material
from .parse import JOINT_KINDS, parse_stage
from .quiet import pybullet
from .shapes import build_shape, carried_pose, erode_hulls, set_ccd

DEFAULT_MARGIN_M = 0.001  #: PyBullet's default collision margin
GLUE_MODELS = ("cluster", "joints", "none")
MATERIAL_TOLERANCE = 0.05  #: a pair of materials combined further off PhysX's value than this warns


class LoaderWarning(UserWarning):
    """Something in the stage the loader cannot model faithfully (it says which prims)."""


@dataclass
class Body:
    """One rigid body as loaded: prim path, PyBullet id and the frame bookkeeping (SI units).

    mass (kg); principal_moments: (3,) kg m^2 about the principal axes; com_local: (3,) centre of
    mass in the prim's frame (m); principal: (4,) wxyz rotation of the principal axes in the prim's
    frame; half_size: largest distance of a collider point from the centre of mass (m); bounds:
    (2, 3) world bounds of the colliders at load time (m); hulls: (k, 3) eroded hulls in the base
    frame (m), None when round primitives are among its colliders; margin: PyBullet's collision
    margin for it (m); material: its physics material; friction, restitution: the values PyBullet
    was given (see ``materials``); ccd_radius: swept-sphere radius (m, 0: none); offset: (position
    (3,), rotation (3, 3)) of its base frame in the PyBullet body that carries it when an intact
    piece does (cluster model), else None: ``body_id`` is its own body.
    """

    path: str
    body_id: int
    mass: float
    principal_moments: np.ndarray
    com_local: np.ndarray
    principal: np.ndarray
    dynamic: bool
    half_size: float = 0.0
    bounds: np.ndarray | None = None
    shapes: int = 1
    hulls: list | None = None
    margin: float = DEFAULT_MARGIN_M
    material: Material = DEFAULT_MATERIAL
    friction: float = 0.0
    restitution: float = 0.0
    ccd_radius: float = 0.0
    offset: tuple | None = None


@dataclass
class Scene:
    """The loaded stage: bodies by prim path, the unit conversion, and how fixed joints are simulated.
    A context manager: leaving the ``with`` block disconnects a client the scene owns."""

    client: int
    bodies: dict
    static_ids: list
    meters_per_unit: float
    kilograms_per_unit: float
    up_axis: str
    gravity: np.ndarray  # (3,) m/s^2
    warnings: list
    owns_client: bool = False
    glue: object = None  # cluster.ClusterModel or joints.JointModel when the stage has fixed joints
    friction_switch: FrictionSwitch | None = None
    static_materials: dict = field(default_factory=dict)  # static PyBullet body id -> Material
    material_values: MaterialValues | None = None  # what PyBullet was given per material (``apply_materials``)

    def __enter__(self) -> "Scene":
        return self

    def __exit__(self, *exc) -> None:
        self.disconnect()

    def step(self) -> list:
        """One simulation step; fixed joints break as UsdPhysics says. Returns the joints broken."""
        if self.glue is not None:
            broke = self.glue.step()
        else:
            pybullet().stepSimulation(physicsClientId=self.client)
            broke = []
        if self.friction_switch is not None:
            self.friction_switch.update(self._switch_items())
        return broke

    def _switch_items(self):
        pb = pybullet()
        seen = set()
        for b in self.bodies.values():
            if not b.dynamic or b.body_id in seen or b.material.static_friction == b.material.dynamic_friction:
                continue
            seen.add(b.body_id)
            v, w = pb.getBaseVelocity(b.body_id, physicsClientId=self.client)
            yield b.body_id, self.material_values.values[b.material][:2], b.half_size, v, w

    def apply_materials(self, *, warn: bool = True, tolerance: float = MATERIAL_TOLERANCE) -> MaterialValues:
        """Give every body and static collider the values that make each pair of materials that can
        touch combine as PhysX combines them (``materials.material_values``), and, with ``warn``, warn
        when some pair is left more than ``tolerance`` (relative) off (``MaterialValues.error`` says it
        either way). Called by ``load`` and whenever a static collider of its own material joins the
        scene (``simulate.add_ground``, whose caller chose that material)."""
        pb = pybullet()
        table = material_values([b.material for b in self.dynamic],
                                [b.material for b in self.bodies.values() if not b.dynamic]
                                + list(self.static_materials.values()))
        given = {}
        for b in self.bodies.values():
            b.friction, _, b.restitution = table.values[b.material]
            given[b.body_id] = (b.friction, b.restitution)
        for body_id, m in self.static_materials.items():
            static, _, restitution = table.values[m]
            given[body_id] = (static, restitution)
        for body_id, (friction, restitution) in sorted(given.items()):
            pb.changeDynamics(body_id, -1, lateralFriction=friction, restitution=restitution,
                              physicsClientId=self.client)
        if self.friction_switch is not None:
            self.friction_switch.resting.clear()  # every body starts again on its static value
        off = {name.replace("_", " "): e for name, e in table.error.items() if e > tolerance}
        if off and warn:
            what = ", ".join(f"{name} by up to {100 * e:.0f} %" for name, e in off.items())
            msg = (f"{len(table.values)} materials: PyBullet gives every pair the product of two per-body values "
                   f"and cannot combine every pair of these as PhysX does: {what}")
            if msg not in self.warnings:
                self.warnings.append(msg)
                warnings.warn(msg, LoaderWarning, stacklevel=3)
        self.material_values = table
        return table

    @property
    def dynamic(self) -> list:
        return [b for b in self.bodies.values() if b.dynamic]

    def base_poses(self, bodies: list):
        """World poses of the bodies' base frames (centre of mass, principal axes), also where an
        intact piece carries them: (positions (n, 3) m, rotations (n, 3, 3)), one PyBullet query per
        PyBullet body however many shards it carries."""
        pb = pybullet()
        ids = sorted({b.body_id for b in bodies})
        index = {i: k for k, i in enumerate(ids)}
        raw = [pb.getBasePositionAndOrientation(i, physicsClientId=self.client) for i in ids]
        pos = np.array([p for p, _ in raw], dtype=np.float64).reshape(-1, 3)
        rot = rotations.matrix(rotations.from_xyzw(np.array([q for _, q in raw], dtype=np.float64).reshape(-1, 4)))
        k = np.array([index[b.body_id] for b in bodies], dtype=np.int64)
        out_pos, out_rot = pos[k], rot[k]
        carried = [j for j, b in enumerate(bodies) if b.offset is not None]
        if carried:
            off_p = np.array([bodies[j].offset[0] for j in carried])
            off_r = np.array([bodies[j].offset[1] for j in carried])
            out_pos[carried] = pos[k[carried]] + np.einsum("nij,nj->ni", rot[k[carried]], off_p)
            out_rot[carried] = rot[k[carried]] @ off_r
        return out_pos, out_rot

    def base_velocities(self, bodies: list):
        """(velocities of the centres of mass (n, 3) m/s, angular velocities (n, 3) rad/s), world
        frame, also where an intact piece carries them: one PyBullet query per PyBullet body."""
        pb = pybullet()
        ids = sorted({b.body_id for b in bodies})
        index = {i: k for k, i in enumerate(ids)}
        raw = [pb.getBaseVelocity(i, physicsClientId=self.client) for i in ids]
        v = np.array([a for a, _ in raw], dtype=np.float64).reshape(-1, 3)
        w = np.array([a for _, a in raw], dtype=np.float64).reshape(-1, 3)
        k = np.array([index[b.body_id] for b in bodies], dtype=np.int64)
        out_v, out_w = v[k], w[k]
        carried = [j for j, b in enumerate(bodies) if b.offset is not None]
        if carried:  # the centre of a carried shard moves with its body's spin about the body's origin
            held = sorted({bodies[j].body_id for j in carried})
            orn = [pb.getBasePositionAndOrientation(i, physicsClientId=self.client)[1] for i in held]
            rot = rotations.matrix(rotations.from_xyzw(np.array(orn, dtype=np.float64).reshape(-1, 4)))
            which = {i: n for n, i in enumerate(held)}
            r = rot[[which[bodies[j].body_id] for j in carried]]
            arm = np.einsum("nij,nj->ni", r, np.array([bodies[j].offset[0] for j in carried]))
            out_v[carried] = v[k[carried]] + np.cross(w[k[carried]], arm)
        return out_v, out_w

    def base_velocity(self, b: Body):
        """(velocity of the centre of mass (3,) m/s, angular velocity (3,) rad/s), world frame."""
        pb = pybullet()
        v, w = (np.asarray(x) for x in pb.getBaseVelocity(b.body_id, physicsClientId=self.client))
        if b.offset is None:
            return v, w
        _, rot = carried_pose(self.client, b.body_id, None)
        return v + np.cross(w, rot @ b.offset[0]), w

    def apply_impulses(self, impulses: list) -> None:
        """Impulses [(Body, (3,) N s)] at bodies' centres of mass, all at once (the bonds of an
        intact piece take them first, and may break)."""
        pb = pybullet()
        for b, j in impulses:
            if b.offset is None:  # its own body
                v, w = pb.getBaseVelocity(b.body_id, physicsClientId=self.client)
                pb.resetBaseVelocity(b.body_id, (np.asarray(v) + np.asarray(j) / b.mass).tolist(), w,
                                     physicsClientId=self.client)
        held = [(b, j) for b, j in impulses if b.offset is not None]
        if held:
            self.glue.apply_impulses(held)

    def prim_poses(self, bodies: list):
        """World poses of the bodies' prim frames: (positions (n, 3) stage units, quaternions (n, 4)
        wxyz), batched."""
        pos, rot = self.base_poses(bodies)
        principal = rotations.matrix(np.array([b.principal for b in bodies], dtype=np.float64).reshape(-1, 4))
        com = np.array([b.com_local for b in bodies], dtype=np.float64).reshape(-1, 3)
        r_prim = rot @ np.swapaxes(principal, 1, 2)
        p_prim = pos - np.einsum("nij,nj->ni", r_prim, com)
        return p_prim / self.meters_per_unit, rotations.quaternion(r_prim)

    def prim_pose(self, path: str):
        """World pose of one prim's frame: (position (3,) in stage units, quaternion (4,) wxyz)."""
        pos, q = self.prim_poses([self.bodies[path]])
        return pos[0], q[0]

    def com_positions(self) -> np.ndarray:
        """(n, 3) centres of mass of the dynamic bodies, metres, in ``dynamic`` order."""
        return self.base_poses(self.dynamic)[0]

    def disconnect(self) -> None:
        if self.owns_client and self.client is not None:
            pybullet().disconnect(self.client)
            self.client = None


def open_stage(stage_or_path):
    """A ``Usd.Stage`` from a stage or a path (``InputError`` for a missing or unreadable file)."""
    from ..usd.source import open_usd

    if isinstance(stage_or_path, (str, os.PathLike)):
        return open_usd(os.fspath(stage_or_path))
    return stage_or_path


@dataclass
class _Loading:
    """What every body of one load needs: the stage, the client, units, margin, materials, warn."""

    stage: object
    client: int
    mpu: float
    kpu: float
    margin: float
    materials: dict
    warn: object

    def material(self, paths) -> Material:
        """The first of the material paths the stage defines, else the default material."""
        for p in paths:
            if p in self.materials:
                return self.materials[p]
        return DEFAULT_MATERIAL


def load(stage_or_path, client=None, *, margin: float = DEFAULT_MARGIN_M, maximal_coordinates: bool = True,
         gravity=None, glue_model: str = "cluster", inspect=None) -> Scene:
    """Load every UsdPhysics rigid body and collider of a stage into PyBullet.

    client: a PyBullet client id (default: a new DIRECT client owned by the scene).
    margin: collision margin in metres; hulls are shrunk by it so the surfaces stay where the stage
        put them. gravity: (3,) m/s^2 to override the stage's PhysicsScene.
    glue_model: how fixed joints are simulated: "cluster" (bodies held together are one compound
        body until their joints break, ``cluster.ClusterModel``), "joints" (one PyBullet constraint
        per joint, ``joints.JointModel``; bodies with round colliders are always jointed), or
        "none" (fixed joints ignored: every body loose).
    inspect(scene): called with the scene once every body is loaded, each its own PyBullet body,
        before the glue model joins any (``verify`` measures the loose bodies on the same load).
    Warnings (``LoaderWarning``) name the prims the loader cannot model.
    """
    pb = pybullet()
    from pxr import UsdGeom, UsdPhysics

    if glue_model not in GLUE_MODELS:
        raise InputError(f"glue model must be one of {', '.join(GLUE_MODELS)}, got {glue_model!r}")
    stage = open_stage(stage_or_path)
    parsed = parse_stage(stage)
    owns = client is None
    if owns:
        client = pb.connect(pb.DIRECT)
    notes: list[str] = []

    def warn(msg):
        notes.append(msg)
        warnings.warn(msg, LoaderWarning, stacklevel=3)

    try:
        mpu = float(UsdGeom.GetStageMetersPerUnit(stage))
        ctx = _Loading(stage, client, mpu, float(UsdPhysics.GetStageKilogramsPerUnit(stage)), margin,
                       {p: read_material(stage.GetPrimAtPath(p)) for p, _ in parsed.get("RigidBodyMaterial", [])},
                       warn)
        up = str(UsdGeom.GetStageUpAxis(stage))
        g = _gravity(parsed, up, mpu) if gravity is None else np.asarray(gravity, float)
        pb.setGravity(*g, physicsClientId=client)
        for kind in JOINT_KINDS:
            if kind != "FixedJoint" and parsed.get(kind):
                paths = ", ".join(p for p, _ in parsed[kind][:5])
                warn(f"{len(parsed[kind])} {kind}(s) not simulated (only fixed joints are supported): {paths}")
        shapes_of, static_shapes = _shapes_by_body(parsed, warn)
        from .joints import jointed_bodies

        # with the joints ignored a jointed body is a free one: maximal coordinates (loose shards as
        # multibody bases step far slower than as free bodies: docs/benchmarks.md)
        jointed = jointed_bodies(parsed) if glue_model != "none" else set()
        bodies: dict[str, Body] = {}
        for path, desc in parsed.get("RigidBody", []):
            if not desc.rigidBodyEnabled:
                continue
            if not shapes_of.get(path):
                warn(f"{path}: rigid body without an enabled collider, not simulated")
                continue
            # measured: PyBullet's fixed constraints between maximal-coordinate bodies do not hold a
            # 20-shard beam (it falls apart); between multibody bases they do
            body = _load_body(ctx, path, desc, shapes_of[path], maximal_coordinates and path not in jointed)
            if body is not None:
                bodies[path] = body
        scene = Scene(client, bodies, [], mpu, ctx.kpu, up, g, notes, owns_client=owns)
        for kind, path, desc in static_shapes:
            _load_static(ctx, scene, kind, path, desc)
        if inspect is not None:
            inspect(scene)
        if parsed.get("FixedJoint") and glue_model != "none":
            scene.glue = _glue(ctx, parsed, bodies, glue_model)
        if any(b.material.static_friction != b.material.dynamic_friction for b in bodies.values() if b.dynamic):
            scene.friction_switch = FrictionSwitch(client)
        scene.apply_materials()
        return scene
    except BaseException:
        if owns:
            pb.disconnect(client)
        raise


def _shapes_by_body(parsed, warn):
    """({body path: [(kind, path, desc)]}, [static (kind, path, desc)]) of the enabled colliders."""
    shapes_of: dict[str, list] = {}
    static = []
    bodies = {p for p, _ in parsed.get("RigidBody", [])}
    for kind, items in parsed.items():
        if not kind.endswith("Shape"):
            continue
        for path, desc in items:
            if not desc.collisionEnabled:
                continue
            if not desc.isValid:
                warn(f"{path}: invalid collider description, skipped")
                continue
            body = str(desc.rigidBody)
            (shapes_of.setdefault(body, []) if body else static).append((kind, path, desc))
    for body in shapes_of:
        if body not in bodies:
            warn(f"{body}: colliders point at a rigid body the parser did not find; skipped")
    return shapes_of, static


def _gravity(parsed, up: str, mpu: float) -> np.ndarray:
    axis = {"X": 0, "Y": 1, "Z": 2}[up]
    default = np.zeros(3)
    default[axis] = -9.81
    scenes = parsed.get("Scene", [])
    if not scenes:
        return default
    d = scenes[0][1]
    direction = np.array(d.gravityDirection, float)
    magnitude = float(d.gravityMagnitude)
    if not np.any(direction) or not np.all(np.isfinite(direction)):
        direction = default / 9.81
    if not math.isfinite(magnitude) or magnitude < 0:
        magnitude = 9.81 / mpu
    return direction / np.linalg.norm(direction) * magnitude * mpu


def _mass_properties(prim, colliders):
    """(mass, principal moments (3,), centre of mass (3,), principal axes wxyz (4,)) in stage units,
    by UsdPhysics' precedence (``RigidBodyAPI.ComputeMassProperties``); the colliders' own mass
    integrals are computed only where the stage leaves them to the engine."""
    from pxr import Gf, UsdPhysics

    by_path = {c.path: c for c in colliders}

    def mass_info(collider_prim):
        mi = UsdPhysics.RigidBodyAPI.MassInformation()
        c = by_path.get(str(collider_prim.GetPath()))
        vol, com, inertia = c.mass_integrals() if c is not None else (0.0, np.zeros(3), np.zeros((3, 3)))
        mi.volume = vol
        mi.centerOfMass = Gf.Vec3f(*map(float, com))
        mi.inertia = Gf.Matrix3f(*map(float, inertia.reshape(-1)))
        mi.localPos = Gf.Vec3f(0, 0, 0)
        mi.localRot = Gf.Quatf(1, 0, 0, 0)
        return mi

    mass, diag, com, axes = UsdPhysics.RigidBodyAPI(prim).ComputeMassProperties(mass_info)
    return float(mass), np.array(diag, float), np.array(com, float), rotations.from_gf(axes)


def _check_finite(path, **values) -> None:
    for name, v in values.items():
        if not np.all(np.isfinite(np.asarray(v, dtype=np.float64))):
            raise InputError(f"{path}: its {name} is not a finite number; fix the stage")


def _load_body(ctx: _Loading, path, desc, shapes, maximal) -> Body | None:
    """One rigid body: colliders, mass properties, principal frame, shape, PyBullet body."""
    pb = pybullet()
    colliders = body_colliders(ctx.stage, shapes, ctx.warn)
    if not colliders:
        ctx.warn(f"{path}: no collider the loader can simulate; body skipped")
        return None
    mass, moments, com, principal = _mass_properties(ctx.stage.GetPrimAtPath(path), colliders)
    position, orientation = np.array(desc.position, float), rotations.from_gf(desc.rotation)
    _check_finite(path, mass=mass, diagonalInertia=moments, centerOfMass=com, principalAxes=principal,
                  transform=np.r_[position, orientation])
    if mass < 0 or np.any(moments < 0):
        raise InputError(f"{path}: negative mass or inertia ({mass:g}, {moments.tolist()}); fix the stage")
    dynamic = not desc.kinematicBody and mass > 0
    if desc.kinematicBody:
        ctx.warn(f"{path}: kinematic body simulated as static")
    r_principal, r_body = rotations.matrix(principal), rotations.matrix(orientation)
    shape = build_shape(colliders, (r_principal, com, ctx.mpu), ctx.margin, ctx.client, ctx.warn)
    base_pos = (position + r_body @ com) * ctx.mpu
    base_rot = r_body @ r_principal
    extent, lo, hi = _extent(colliders, r_principal, com, ctx.mpu, base_pos, base_rot)
    material = ctx.material([c.material for c in colliders])
    mass_si = mass * ctx.kpu if dynamic else 0.0
    body_id = pb.createMultiBody(
        baseMass=mass_si, baseCollisionShapeIndex=shape.shape_id, basePosition=base_pos.tolist(),
        baseOrientation=rotations.to_xyzw(rotations.quaternion(base_rot)).tolist(),
        # measured: a maximal-coordinate body's compound children keep PyBullet's default 1 mm
        # margin whatever changeDynamics sets (0.8 mm initial overlaps); as a multibody base they take it
        useMaximalCoordinates=maximal and not shape.compound, physicsClientId=ctx.client,
    )
    inertia_si = moments * ctx.kpu * ctx.mpu**2 if dynamic else np.zeros(3)
    # the mass goes with the inertia: with maximal coordinates PyBullet zeroes a mass left out here
    # friction and restitution: Scene.apply_materials, once every body's material is known
    pb.changeDynamics(body_id, -1, mass=mass_si, localInertiaDiagonal=inertia_si.tolist(), linearDamping=0.0,
                      angularDamping=0.0, collisionMargin=shape.margin, physicsClientId=ctx.client)
    ccd = max(0.5 * shape.depth, 0.0) if dynamic and shape.hulls is not None and shape.parts == 1 else 0.0
    if maximal and not shape.compound:  # multibody bodies are never swept
        set_ccd(pb, body_id, ccd, ctx.client)
    if dynamic:
        v = np.array(desc.linearVelocity, float) * ctx.mpu
        w = np.radians(np.array(desc.angularVelocity, float))
        _check_finite(path, velocity=v, angularVelocity=w)
        if v.any() or w.any():
            pb.resetBaseVelocity(body_id, v.tolist(), w.tolist(), physicsClientId=ctx.client)
        if desc.startsAsleep:
            pb.changeDynamics(body_id, -1, activationState=pb.ACTIVATION_STATE_SLEEP, physicsClientId=ctx.client)
    return Body(path, body_id, mass_si, inertia_si, com * ctx.mpu, principal, dynamic, half_size=extent,
                bounds=np.array([lo, hi]), shapes=shape.parts, hulls=shape.hulls, margin=shape.margin,
                material=material, ccd_radius=ccd)


def _extent(colliders, r_principal, com, mpu, base_pos, base_rot):
    """(largest distance of a collider point from the centre of mass (m), world bounds lo, hi (3,))."""
    pts, pad = [], []
    for c in colliders:
        if c.kind == "hull":
            pts += list(c.hulls)
            pad += [np.zeros(len(h)) for h in c.hulls]
        else:
            pts.append(c.position[None])
            pad.append(np.array([c.radius + c.half_height]))
    local = (np.vstack(pts) - com) @ r_principal * mpu
    reach = np.concatenate(pad) * mpu
    world = local @ base_rot.T + base_pos
    extent = float((np.linalg.norm(local, axis=1) + reach).max())
    return extent, (world - reach[:, None]).min(0), (world + reach[:, None]).max(0)


def _load_static(ctx: _Loading, scene: Scene, kind, path, desc) -> None:
    """A collider without a rigid body: a static PyBullet body at its world pose."""
    pb = pybullet()
    from pxr import Usd, UsdGeom

    prim = ctx.stage.GetPrimAtPath(path)
    xf = np.array(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(Usd.TimeCode.Default()))
    _check_finite(path, transform=xf)
    material = ctx.material([str(m) for m in desc.materials])
    if kind == "PlaneShape":
        axis = {"X": 0, "Y": 1, "Z": 2}[str(desc.axis).split(".")[-1]]
        normal = xf[axis, :3] / np.linalg.norm(xf[axis, :3])
        shape = pb.createCollisionShape(pb.GEOM_PLANE, planeNormal=[0, 0, 1], physicsClientId=ctx.client)
        rot = rotations.rotation_between(np.array([0.0, 0.0, 1.0]), normal)
        body = pb.createMultiBody(0, shape, basePosition=(xf[3, :3] * ctx.mpu).tolist(),
                                  baseOrientation=rotations.to_xyzw(rotations.quaternion(rot)).tolist(),
                                  physicsClientId=ctx.client)
    elif kind in ("MeshShape", "CubeShape"):
        if kind == "MeshShape":
            m = UsdGeom.Mesh(prim)
            world = (np.asarray(m.GetPointsAttr().Get(), float) @ xf[:3, :3] + xf[3, :3]) * ctx.mpu
        else:
            (collider,) = body_colliders(ctx.stage, [(kind, path, desc)], ctx.warn)
            world = collider.hulls[0] * ctx.mpu  # the parser's frame is the world for static colliders
        if kind == "MeshShape" and desc.approximation == "none":
            from ..geometry.polygons import fan_triangles_of_counts

            tris, _ = fan_triangles_of_counts(m.GetFaceVertexCountsAttr().Get(), m.GetFaceVertexIndicesAttr().Get())
            shape = pb.createCollisionShape(pb.GEOM_MESH, vertices=world.tolist(), indices=tris.reshape(-1).tolist(),
                                            physicsClientId=ctx.client)
        else:
            (shrunk,), _, _ = erode_hulls([world], ctx.margin)
            shape = pb.createCollisionShape(pb.GEOM_MESH, vertices=shrunk.tolist(), physicsClientId=ctx.client)
        body = pb.createMultiBody(0, shape, physicsClientId=ctx.client)
    else:
        ctx.warn(f"{path}: static {kind} colliders are not supported; ignored")
        return
    scene.static_ids.append(body)
    scene.static_materials[body] = material


def _glue(ctx: _Loading, parsed, bodies: dict, model: str):
    """The scene's fixed joints as a ``ClusterModel`` or a ``JointModel`` (None when none joins two
    loaded bodies)."""
    from .cluster import ClusterModel
    from .jointbonds import bonds_from_joints
    from .joints import JointModel, fixed_joints, load_fixed_joints

    if model == "cluster":
        found = fixed_joints(parsed, bodies, ctx.warn)
        if not found:
            return None
        # numbered by name, then path: the leaves of a levels asset (under their chunks' prims) come
        # in the order of the flat asset's shards, so the same glue simulates the same
        shards = sorted({id(b): b for _, _, b0, b1 in found for b in (b0, b1)}.values(),
                        key=lambda b: (b.path.rsplit("/", 1)[-1], b.path))
        if all(b.hulls is not None for b in shards):
            return ClusterModel(ctx.client, shards, bonds_from_joints(ctx.stage, found, shards, ctx.mpu, ctx.kpu))
        ctx.warn("jointed bodies with round colliders: fixed joints simulated as PyBullet constraints")
    skipped_joints_named = model == "cluster"  # fixed_joints warned of them above
    joints = load_fixed_joints(ctx.stage, parsed, bodies, ctx.client, ctx.mpu, ctx.kpu,
                               _ignore if skipped_joints_named else ctx.warn)
    if not joints:
        return None
    glue = JointModel(ctx.client, joints, list(bodies.values()))
    glue.filter_touching({b.body_id: b.bounds for b in bodies.values()}, ctx.margin)
    return glue


def _ignore(message: str) -> None:
    """A warning callback that says nothing (what it would say was said already)."""
