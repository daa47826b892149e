"""``usdfracture info``: what is in a fractured stage, read back from the file (not from memory)."""
from __future__ import annotations

import numpy as np

from ..errors import InputError
from .source import open_usd


def fracture_roots(stage) -> list:
    """Prims carrying the UsdFractureAPI schema (read from apiSchemas, so it works without the plugin)."""
    from pxr import Usd

    roots = []
    for prim in stage.Traverse(Usd.TraverseInstanceProxies(Usd.PrimAllPrimsPredicate)):
        schemas = prim.GetMetadata("apiSchemas")
        if schemas is not None and "UsdFractureAPI" in schemas.GetAddedOrExplicitItems():
            roots.append(prim)
    return roots


def polyhedron_volume(points: np.ndarray, counts, indices) -> float:
    """Signed volume of a closed polygon mesh (points (k, 3), USD face counts and indices)."""
    from ..geometry.mass import polyhedra_mass_properties
    from ..geometry.polygons import fan_triangles_of_counts

    tris, _ = fan_triangles_of_counts(counts, indices)
    volume, _, _ = polyhedra_mass_properties(points, tris, np.zeros(len(tris), np.int64), 1, points.mean(0)[None])
    return float(volume[0])


def shard_meshes(root) -> list:
    """The render Mesh of every shard (rigid body) under a fracture root: the body itself when it
    is a Mesh, else its one Mesh child without a collider (a detailed shard)."""
    from pxr import UsdGeom, UsdPhysics

    out = []
    for body in root.GetChildren():
        if not body.HasAPI(UsdPhysics.RigidBodyAPI):
            continue
        if body.IsA(UsdGeom.Mesh):
            out.append((body, body))
            continue
        render = [c for c in body.GetChildren() if c.IsA(UsdGeom.Mesh) and not c.HasAPI(UsdPhysics.CollisionAPI)]
        if len(render) == 1:
            out.append((body, render[0]))
    return out


def _decomposed(body) -> bool:
    """Whether a shard's collider carries a convex decomposition: the body's own Mesh, or a detailed
    shard's collider child."""
    from pxr import UsdPhysics

    return body.HasAPI("UsdFractureHullsAPI") or any(
        c.HasAPI("UsdFractureHullsAPI") and c.HasAPI(UsdPhysics.CollisionAPI) for c in body.GetChildren())


def fracture_summary(stage, root) -> dict:
    """One fracture root read back: its source, method, seed, shards (and the count it recorded),
    volume of the shard meshes against the recorded source volume, mass, bounds, bonds."""
    from pxr import Usd, UsdGeom, UsdPhysics

    cache = UsdGeom.XformCache(Usd.TimeCode.Default())
    shards = shard_meshes(root)
    volume, mass, lo, hi = 0.0, 0.0, np.full(3, np.inf), np.full(3, -np.inf)
    for body, mesh in shards:
        m = UsdGeom.Mesh(mesh)
        pts = np.asarray(m.GetPointsAttr().Get(), dtype=np.float64)
        volume += polyhedron_volume(pts, m.GetFaceVertexCountsAttr().Get(), m.GetFaceVertexIndicesAttr().Get())
        mass += float(UsdPhysics.MassAPI(body).GetMassAttr().Get() or 0.0)
        xf = np.array(cache.GetLocalToWorldTransform(mesh))
        world = pts @ xf[:3, :3] + xf[3, :3]
        lo, hi = np.minimum(lo, world.min(0)), np.maximum(hi, world.max(0))

    def get(name):
        a = root.GetAttribute(name)
        return a.Get() if a and a.HasAuthoredValue() else None

    src_vol = get("usdfracture:sourceVolume")
    source = root.GetRelationship("usdfracture:sourcePrim")
    targets = source.GetTargets() if source else []
    bonds = root.GetChild("Bonds")
    return {
        "source": str(targets[0]) if targets else None,
        "method": get("usdfracture:method"),
        "seed": get("usdfracture:seed"),
        "shards": len(shards),
        "recorded_shards": get("usdfracture:shardCount"),
        "volume": volume,
        "source_volume": src_vol,
        "volume_error": abs(volume - src_vol) / src_vol if src_vol else None,
        "mass": mass,
        "density": get("usdfracture:density"),
        "chord_error": get("usdfracture:chordError"),
        "bounds": [lo.tolist(), hi.tolist()] if shards else None,
        "bonds": sum(1 for c in bonds.GetChildren() if c.IsA(UsdPhysics.FixedJoint)) if bonds else 0,
        "decomposed_shards": sum(1 for body, _ in shards if _decomposed(body)),
    }


def stage_info(path: str) -> dict:
    """Summary of a fractured stage: metadata, then each fracture root's ``fracture_summary``."""
    from pxr import UsdGeom, UsdPhysics

    stage = open_usd(path)
    roots = fracture_roots(stage)
    if not roots:
        raise InputError(f"{path}: no fractured prim (nothing carries UsdFractureAPI)")
    report = {
        "stage": path,
        "upAxis": str(UsdGeom.GetStageUpAxis(stage)),
        "metersPerUnit": UsdGeom.GetStageMetersPerUnit(stage),
        "kilogramsPerUnit": UsdPhysics.GetStageKilogramsPerUnit(stage),
    }
    for root in roots:
        report[str(root.GetPath())] = fracture_summary(stage, root)
    return report
