"""``usdfracture info``: what is in a fractured stage, read back from the file (not from memory)."""
from __future__ import annotations

import numpy as np

from .errors import InputError
from .source import open_usd


def fracture_roots(stage) -> list:
    """Prims carrying the FractureAPI schema (read from apiSchemas, so it works without the plugin)."""
    from pxr import Usd

    roots = []
    for prim in stage.Traverse(Usd.TraverseInstanceProxies(Usd.PrimAllPrimsPredicate)):
        schemas = prim.GetMetadata("apiSchemas")
        if schemas is not None and "FractureAPI" in schemas.GetAddedOrExplicitItems():
            roots.append(prim)
    return roots


def polyhedron_volume(points: np.ndarray, counts, indices) -> float:
    """Signed volume of a closed polygon mesh (points (k, 3), USD face counts and indices)."""
    from .mass import polyhedra_mass_properties
    from .polygons import fan_triangles_of_counts

    tris, _ = fan_triangles_of_counts(counts, indices)
    volume, _, _ = polyhedra_mass_properties(points, tris, np.zeros(len(tris), np.int64), 1, points.mean(0)[None])
    return float(volume[0])


def stage_info(path: str) -> dict:
    """Summary of a fractured stage: metadata, fracture roots, shard count, volume, mass, bounds."""
    from pxr import Usd, UsdGeom, UsdPhysics

    stage = open_usd(path)
    roots = fracture_roots(stage)
    if not roots:
        raise InputError(f"{path}: no fractured prim (nothing carries FractureAPI)")
    report = {
        "stage": path,
        "upAxis": str(UsdGeom.GetStageUpAxis(stage)),
        "metersPerUnit": UsdGeom.GetStageMetersPerUnit(stage),
        "kilogramsPerUnit": UsdPhysics.GetStageKilogramsPerUnit(stage),
    }
    cache = UsdGeom.XformCache(Usd.TimeCode.Default())
    for root in roots:
        shards = [c for c in root.GetChildren() if c.IsA(UsdGeom.Mesh) and c.HasAPI(UsdPhysics.RigidBodyAPI)]
        volume, mass, lo, hi = 0.0, 0.0, np.full(3, np.inf), np.full(3, -np.inf)
        for s in shards:
            m = UsdGeom.Mesh(s)
            pts = np.asarray(m.GetPointsAttr().Get(), dtype=np.float64)
            volume += polyhedron_volume(pts, m.GetFaceVertexCountsAttr().Get(), m.GetFaceVertexIndicesAttr().Get())
            mass += float(UsdPhysics.MassAPI(s).GetMassAttr().Get() or 0.0)
            xf = np.array(cache.GetLocalToWorldTransform(s))
            world = pts @ xf[:3, :3] + xf[3, :3]
            lo, hi = np.minimum(lo, world.min(0)), np.maximum(hi, world.max(0))

        def get(name):
            a = root.GetAttribute(name)
            return a.Get() if a else None

        src_vol = get("fracture:sourceVolume")
        source = root.GetRelationship("fracture:sourcePrim")
        targets = source.GetTargets() if source else []
        report[str(root.GetPath())] = {
            "source": str(targets[0]) if targets else None,
            "method": get("fracture:method"),
            "seed": get("fracture:seed"),
            "shards": len(shards),
            "volume": volume,
            "source_volume": src_vol,
            "volume_error": abs(volume - src_vol) / src_vol if src_vol else None,
            "mass": mass,
            "density": get("fracture:density"),
            "chord_error": get("fracture:chordError"),
            "bounds": [lo.tolist(), hi.tolist()] if shards else None,
            "bonds": sum(1 for c in root.GetChild("Bonds").GetChildren() if c.IsA(UsdPhysics.FixedJoint))
            if root.GetChild("Bonds") else 0,
            "decomposed_shards": sum(1 for c in shards if c.HasAPI("FractureHullsAPI")),
        }
    return report
