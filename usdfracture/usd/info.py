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


CHUNK_API = "UsdFractureChunkAPI"  #: on the Xform of a chunk of shards (fracture levels)


def is_chunk(prim) -> bool:
    """Whether a prim is a chunk of shards (``levelstage``), by its apiSchemas."""
    schemas = prim.GetMetadata("apiSchemas")
    return schemas is not None and CHUNK_API in schemas.GetAddedOrExplicitItems()


def shard_meshes(root) -> list:
    """(body, render Mesh) of every shard under a fracture root: the shard itself when it is a Mesh
    body, else its one Mesh child without a collider (a detailed shard); the shards of a chunk
    (fracture levels) each with the rigid body they are in, the chunk or the shard itself, as the
    root's ``fractureLevel`` variant says."""
    from pxr import UsdPhysics

    out = []
    for child in root.GetChildren():
        if is_chunk(child):
            for leaf in child.GetChildren():
                body = leaf if leaf.HasAPI(UsdPhysics.RigidBodyAPI) else child
                mesh = _render_mesh(leaf)
                if mesh is not None and body.HasAPI(UsdPhysics.RigidBodyAPI):
                    out.append((body, mesh))
            continue
        mesh = _render_mesh(child)
        if mesh is not None and child.HasAPI(UsdPhysics.RigidBodyAPI):
            out.append((child, mesh))
    return out


def _render_mesh(prim):
    """A shard's render Mesh: the prim itself when it is a Mesh, else its one Mesh child without a
    collider (None: neither)."""
    from pxr import UsdGeom, UsdPhysics

    if prim.IsA(UsdGeom.Mesh):
        return prim
    render = [c for c in prim.GetChildren() if c.IsA(UsdGeom.Mesh) and not c.HasAPI(UsdPhysics.CollisionAPI)]
    return render[0] if len(render) == 1 else None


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
    for body in dict.fromkeys(body for body, _ in shards):  # a chunk body once for all its shards
        mass += float(UsdPhysics.MassAPI(body).GetMassAttr().Get() or 0.0)
    for _, mesh in shards:
        m = UsdGeom.Mesh(mesh)
        pts = np.asarray(m.GetPointsAttr().Get(), dtype=np.float64)
        volume += polyhedron_volume(pts, m.GetFaceVertexCountsAttr().Get(), m.GetFaceVertexIndicesAttr().Get())
        xf = np.array(cache.GetLocalToWorldTransform(mesh))
        world = pts @ xf[:3, :3] + xf[3, :3]
        lo, hi = np.minimum(lo, world.min(0)), np.maximum(hi, world.max(0))

    def get(name):
        a = root.GetAttribute(name)
        return a.Get() if a and a.HasAuthoredValue() else None

    src_vol = get("usdfracture:sourceVolume")
    source = root.GetRelationship("usdfracture:sourcePrim")
    targets = source.GetTargets() if source else []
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
        "bonds": _bond_count(root),
        "decomposed_shards": sum(1 for body, _ in shards if _decomposed(body)),
        **({"levels": levels_summary(root)} if any(is_chunk(c) for c in root.GetChildren()) else {}),
    }


def levels_summary(root) -> dict:
    """The chunk tree of a levels fracture root: levels, level-1 chunks, shards per chunk (min,
    median, max), bonds per level (level 1 first), each level's tensile strength (Pa), the
    ``fractureLevel`` variant selected and the rigid bodies and joints that selection simulates
    (the levels between 1 and the shards are in the bond levels only)."""
    from pxr import UsdPhysics

    chunks = [c for c in root.GetChildren() if is_chunk(c)]
    leaves = np.array([sum(1 for leaf in c.GetChildren() if _render_mesh(leaf) is not None) for c in chunks])
    table = root.GetChild("Bonds")

    def get(name):
        a = table.GetAttribute(f"usdfracture:bonds:{name}") if table else None
        return a.Get() if a and a.HasAuthoredValue() else None

    level = np.asarray(get("level") or [], np.int64)
    strengths = [float(v) for v in (get("levelTensileStrength") or [])]
    selection = root.GetVariantSets().GetVariantSet("fractureLevel").GetVariantSelection()
    bodies = sum(1 for c in chunks for p in [c, *c.GetChildren()] if p.HasAPI(UsdPhysics.RigidBodyAPI))
    return {"levels": len(strengths), "chunks": len(chunks),
            "shards_per_chunk": {"min": int(leaves.min()), "median": float(np.median(leaves)), "max": int(leaves.max())},
            "bonds_per_level": np.bincount(level, minlength=len(strengths) + 1)[1:].tolist(),
            "level_strength_pa": strengths, "fractureLevel": selection, "bodies": bodies, "joints": _joints(root)}


def _bond_count(root) -> int:
    """The bonds of a fracture root: the rows of its bond table (a levels asset's shard bonds, whichever
    variant is selected), else its fixed joints."""
    table = root.GetChild("Bonds")
    pairs = table.GetAttribute("usdfracture:bonds:shards") if table else None
    if pairs and pairs.HasAuthoredValue():
        return len(pairs.Get())
    return _joints(root)


def _joints(root) -> int:
    """The fixed joints in a fracture root's bond scopes (``Bonds``, and ``ChunkBonds`` with levels)."""
    from pxr import UsdPhysics

    scopes = [root.GetChild(name) for name in ("Bonds", "ChunkBonds")]
    return sum(1 for scope in scopes if scope for c in scope.GetChildren() if c.IsA(UsdPhysics.FixedJoint))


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
