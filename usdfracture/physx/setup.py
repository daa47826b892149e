"""What a PhysX run adds over a stage as written (a ground, gravity, one friction, a projectile,
initial velocities, solver iterations), as a small layer that sublayers the stage: ovphysx reads
files, so the run's scene is a file too, and the asset itself is never edited.

``Setup`` is the plan (SI units); ``write_setup`` turns it into that layer with usd-core.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError

ROOT = "/UsdfractureRun"  #: where the run's own prims live (a root prim of the run's layer)
PROJECTILE = ROOT + "/Projectile"
GROUND_HALF_SIZE_M = 500.0  #: the ground box spans this far each way from the origin
GROUND_THICKNESS_M = 1.0
STANDARD_GRAVITY = 9.81  #: m/s^2 along -up when the stage has no physics scene


@dataclass(frozen=True)
class Projectile:
    """A sphere of ``mass`` kg and ``radius`` m starting at ``start`` (3,) m with ``velocity`` (3,) m/s."""

    start: tuple
    velocity: tuple
    mass: float = 5.0
    radius: float = 0.1


@dataclass(frozen=True)
class Setup:
    """One PhysX run over a stage, in SI units.

    gravity: (3,) m/s^2, or None for the stage's own physics scene (standard gravity along -up
    when it has none); ground: height (m along the up axis) of the top of a static ground box, or
    None for none; friction: every dynamic body and the ground made of one material of this static
    and dynamic friction (restitution 0), or None to keep the materials as bound; velocities:
    {body path: (linear (3,) m/s, angular (3,) rad/s)} at the start; position_iterations,
    velocity_iterations: PhysX's solver iterations on every dynamic body
    (``physxRigidBody:solverPositionIterationCount``, default 16, and
    ``physxRigidBody:solverVelocityIterationCount``, default 1), or None to keep what the stage says.
    """

    gravity: tuple | None = None
    ground: float | None = None
    friction: float | None = None
    velocities: dict = field(default_factory=dict)
    projectile: Projectile | None = None
    position_iterations: int | None = None
    velocity_iterations: int | None = None


def stage_units(stage) -> tuple[float, float, str]:
    """(metres per unit, kilograms per unit, up axis token) the stage declares."""
    from pxr import UsdGeom, UsdPhysics

    return (float(UsdGeom.GetStageMetersPerUnit(stage)), float(UsdPhysics.GetStageKilogramsPerUnit(stage)),
            str(UsdGeom.GetStageUpAxis(stage)))


def write_setup(stage, stage_path: str, setup: Setup, out: str, bodies: list) -> str:
    """Write the layer at ``out`` (``.usda``): it sublayers ``stage_path`` (``stage``, opened with
    usd-core) and adds ``setup`` for the dynamic rigid bodies ``bodies`` (prim paths). Returns ``out``."""
    from pxr import Sdf

    for what, n in (("position", setup.position_iterations), ("velocity", setup.velocity_iterations)):
        if n is not None and not (isinstance(n, int) and 1 <= n <= 255):
            raise InputError(f"PhysX solver {what} iterations must be an integer from 1 to 255, got {n}")
    mpu, kpu, up = stage_units(stage)
    layer = Sdf.Layer.CreateNew(out)
    layer.subLayerPaths.append(os.path.abspath(stage_path).replace(os.sep, "/"))
    layer.pseudoRoot.SetInfo("upAxis", up)
    layer.pseudoRoot.SetInfo("metersPerUnit", mpu)
    layer.pseudoRoot.SetInfo("kilogramsPerUnit", kpu)
    if stage.GetDefaultPrim():
        layer.defaultPrim = stage.GetDefaultPrim().GetName()
    with Sdf.ChangeBlock():
        Sdf.CreatePrimInLayer(layer, ROOT).specifier = Sdf.SpecifierDef
        layer.GetPrimAtPath(ROOT).typeName = "Scope"
        _scene(layer, stage, setup, mpu, up)
        material = _material(layer, setup.friction) if setup.friction is not None else None
        if setup.ground is not None:
            _ground(layer, setup.ground / mpu, up, mpu, material)
        for path in bodies:
            _body_overrides(layer, path, setup, material, mpu)
            _stored_hulls(layer, stage, path)
        if setup.projectile is not None:
            _projectile(layer, setup.projectile, mpu, kpu)
    layer.Save()
    return out


def _attr(spec, name, type_name, value, uniform=False):
    from pxr import Sdf

    a = Sdf.AttributeSpec(spec, name, type_name, Sdf.VariabilityUniform if uniform else Sdf.VariabilityVarying)
    a.default = value
    return a


def _apply(spec, *schemas):
    from pxr import Sdf

    spec.SetInfo("apiSchemas", Sdf.TokenListOp.Create(prependedItems=list(schemas)))


def _over(layer, path):
    from pxr import Sdf

    spec = Sdf.CreatePrimInLayer(layer, path)
    spec.specifier = Sdf.SpecifierOver
    return spec


def _scene(layer, stage, setup: Setup, mpu: float, up: str) -> None:
    """The stage's physics scenes get the run's gravity (and CCD for a projectile); a stage without
    one gets one of standard gravity along -up."""
    from pxr import Gf, Sdf, UsdPhysics

    T = Sdf.ValueTypeNames
    scenes = [p.GetPath() for p in stage.Traverse() if p.IsA(UsdPhysics.Scene)]
    g = setup.gravity
    if not scenes:
        spec = Sdf.CreatePrimInLayer(layer, ROOT + "/PhysicsScene")
        spec.specifier, spec.typeName = Sdf.SpecifierDef, "PhysicsScene"
        scenes = [spec.path]
        if g is None:
            g = tuple(-STANDARD_GRAVITY * float(up == a) for a in "XYZ")
    for path in scenes:
        spec = layer.GetPrimAtPath(path) or _over(layer, path)
        if g is not None:
            size = float(np.linalg.norm(g))
            direction = np.asarray(g, float) / size if size > 0 else np.array([0.0, 0.0, -1.0])
            _attr(spec, "physics:gravityDirection", T.Vector3f, Gf.Vec3f(*direction.tolist()))
            _attr(spec, "physics:gravityMagnitude", T.Float, size / mpu)
        if setup.projectile is not None:
            _apply(spec, "PhysxSceneAPI")
            _attr(spec, "physxScene:enableCCD", T.Bool, True)


def _material(layer, friction: float) -> str:
    from pxr import Sdf

    if not (math.isfinite(friction) and friction >= 0):
        raise InputError(f"friction must be a non-negative number, got {friction}")
    T = Sdf.ValueTypeNames
    spec = Sdf.CreatePrimInLayer(layer, ROOT + "/Material")
    spec.specifier, spec.typeName = Sdf.SpecifierDef, "Material"
    _apply(spec, "PhysicsMaterialAPI")
    _attr(spec, "physics:staticFriction", T.Float, float(friction))
    _attr(spec, "physics:dynamicFriction", T.Float, float(friction))
    _attr(spec, "physics:restitution", T.Float, 0.0)
    return str(spec.path)


def _bind(spec, material: str) -> None:
    from pxr import Sdf

    rel = Sdf.RelationshipSpec(spec, "material:binding:physics", custom=False)
    rel.targetPathList.explicitItems = [Sdf.Path(material)]


def _ground(layer, top: float, up: str, mpu: float, material: str | None) -> None:
    """A static box whose top face is at ``top`` stage units along the up axis."""
    from pxr import Gf, Sdf

    T = Sdf.ValueTypeNames
    axis = "XYZ".index(up)
    spec = Sdf.CreatePrimInLayer(layer, ROOT + "/Ground")
    spec.specifier, spec.typeName = Sdf.SpecifierDef, "Cube"
    _apply(spec, "PhysicsCollisionAPI", *(["MaterialBindingAPI"] if material else []))
    _attr(spec, "size", T.Double, 1.0)
    centre = [0.0, 0.0, 0.0]
    centre[axis] = top - 0.5 * GROUND_THICKNESS_M / mpu
    scale = [2 * GROUND_HALF_SIZE_M / mpu] * 3
    scale[axis] = GROUND_THICKNESS_M / mpu
    _attr(spec, "xformOp:translate", T.Double3, Gf.Vec3d(*centre))
    _attr(spec, "xformOp:scale", T.Float3, Gf.Vec3f(*scale))
    _attr(spec, "xformOpOrder", T.TokenArray, ["xformOp:translate", "xformOp:scale"], uniform=True)
    if material:
        _bind(spec, material)


def _body_overrides(layer, path: str, setup: Setup, material: str | None, mpu: float) -> None:
    from pxr import Gf, Sdf

    T = Sdf.ValueTypeNames
    v = setup.velocities.get(path)
    iterations = {"physxRigidBody:solverPositionIterationCount": setup.position_iterations,
                  "physxRigidBody:solverVelocityIterationCount": setup.velocity_iterations}
    iterations = {k: n for k, n in iterations.items() if n is not None}
    if material is None and v is None and not iterations:
        return
    spec = _over(layer, path)
    schemas = (["MaterialBindingAPI"] if material else []) + (["PhysxRigidBodyAPI"] if iterations else [])
    if schemas:
        _apply(spec, *schemas)
    if material:
        _bind(spec, material)
    if v is not None:
        lin, ang = (np.asarray(x, float) for x in v)
        _attr(spec, "physics:velocity", T.Vector3f, Gf.Vec3f(*(lin / mpu).tolist()))
        _attr(spec, "physics:angularVelocity", T.Vector3f, Gf.Vec3f(*np.degrees(ang).tolist()))
    for name, n in iterations.items():
        _attr(spec, name, T.Int, int(n))


def _stored_hulls(layer, stage, path: str) -> None:
    """A body whose collider stores its convex decomposition (``UsdFractureHullsAPI``: the body's
    own Mesh, or a detailed shard's collider child) collides in PhysX as those hulls: the collider
    is disabled and each hull becomes a guide Mesh child of the body (``convexHull``, the collider's
    physics material), as PhysX would otherwise decompose the mesh itself and overlap the neighbours."""
    from pxr import Sdf, UsdPhysics
    from scipy.spatial import ConvexHull

    body = stage.GetPrimAtPath(path)
    colliders = [p for p in [body, *body.GetChildren()]
                 if p.HasAPI(UsdPhysics.CollisionAPI) and p.HasAPI("UsdFractureHullsAPI")]
    T = Sdf.ValueTypeNames
    for collider in colliders:
        points = np.asarray(collider.GetAttribute("usdfracture:hulls:points").Get() or [], np.float64)
        counts = np.asarray(collider.GetAttribute("usdfracture:hulls:counts").Get() or [], np.int64)
        if not len(counts) or counts.sum() != len(points):
            continue
        _attr(_over(layer, str(collider.GetPath())), "physics:collisionEnabled", T.Bool, False)
        material = collider.GetRelationship("material:binding:physics")
        targets = material.GetTargets() if material else []
        starts = np.concatenate([[0], np.cumsum(counts)])
        for k in range(len(counts)):
            hull = points[starts[k]:starts[k + 1]]
            faces = ConvexHull(hull).simplices
            spec = Sdf.PrimSpec(_over(layer, path), f"{collider.GetName()}_hull{k}", Sdf.SpecifierDef, "Mesh")
            _apply(spec, "PhysicsCollisionAPI", "PhysicsMeshCollisionAPI", *(["MaterialBindingAPI"] if targets else []))
            _attr(spec, "points", T.Point3fArray, hull.astype(np.float32).tolist())
            _attr(spec, "faceVertexCounts", T.IntArray, [3] * len(faces))
            _attr(spec, "faceVertexIndices", T.IntArray, faces.reshape(-1).tolist())
            _attr(spec, "physics:approximation", T.Token, "convexHull", uniform=True)
            _attr(spec, "purpose", T.Token, "guide", uniform=True)
            if targets:
                rel = Sdf.RelationshipSpec(spec, "material:binding:physics", False)
                rel.targetPathList.explicitItems = list(targets)


def _projectile(layer, shot: Projectile, mpu: float, kpu: float) -> None:
    from pxr import Gf, Sdf

    T = Sdf.ValueTypeNames
    spec = Sdf.CreatePrimInLayer(layer, PROJECTILE)
    spec.specifier, spec.typeName = Sdf.SpecifierDef, "Sphere"
    _apply(spec, "PhysicsRigidBodyAPI", "PhysicsCollisionAPI", "PhysicsMassAPI", "PhysxRigidBodyAPI")
    _attr(spec, "radius", T.Double, shot.radius / mpu)
    _attr(spec, "physics:mass", T.Float, shot.mass / kpu)
    _attr(spec, "physics:velocity", T.Vector3f, Gf.Vec3f(*(np.asarray(shot.velocity, float) / mpu).tolist()))
    _attr(spec, "physxRigidBody:enableCCD", T.Bool, True)
    _attr(spec, "xformOp:translate", T.Double3, Gf.Vec3d(*(np.asarray(shot.start, float) / mpu).tolist()))
    _attr(spec, "xformOpOrder", T.TokenArray, ["xformOp:translate"], uniform=True)
