"""The source's own per-face materials on the shards' surface faces.

A source Mesh may bind materials to sets of its faces (``materialBind`` GeomSubsets). Each shard
face on the source's surface keeps the material its source face had: a shard's surface faces are
split into one subset per source material (``surface_<material name>``), next to ``interior``
(the cut faces) and ``surface`` (faces whose source face had none of its own: the prim's binding,
or ``Looks/Surface``); together a ``partition`` of the ``materialBind`` family. They are authored
into the output layer over the shard meshes wherever those are written (the shard layers hold
``surface`` and ``interior`` as for any source); a ``surface`` subset left with no face is
deactivated.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ShardMaterials:
    """One shard's subsets: ``mesh`` (its Mesh's path below the holder), ``had_subsets`` (the shard
    layers gave it ``surface`` and ``interior``), ``subsets`` {name: (material path, face indices)}."""

    mesh: str
    had_subsets: bool
    subsets: dict


def subset_names(materials: list) -> list:
    """``surface_<material name>`` for each material path, made unique."""
    from pxr import Sdf, Tf

    names, seen = [], set()
    for k, path in enumerate(materials):
        name = "surface_" + Tf.MakeValidIdentifier(Sdf.Path(path).name)
        if name in seen:
            name = f"{name}_{k}"
        seen.add(name)
        names.append(name)
    return names


def plan_shard_materials(block, materials: list, default_surface: str) -> list:
    """[``ShardMaterials``] of the shards of a ``ShardBlock`` whose surface faces carry a source
    material (none when the source binds no material to its faces)."""
    data = block.data
    own = data.surface_material
    if own is None or not np.any(own >= 0):
        return []
    names = subset_names(materials)
    detailed = block.collider is not None
    face_start = data.face_start
    plans = []
    for i, name in enumerate(block.names):
        f0, f1 = int(face_start[i]), int(face_start[i + 1])
        mine = own[f0:f1]
        cut = data.is_cut[f0:f1]
        if not np.any(mine >= 0):
            continue
        subsets = {"surface": (default_surface, np.flatnonzero(~cut & (mine < 0)))}
        if cut.any():
            subsets["interior"] = (block.interior, np.flatnonzero(cut))
        for k in np.unique(mine[mine >= 0]).tolist():
            subsets[names[k]] = (materials[k], np.flatnonzero(mine == k))
        plans.append(ShardMaterials(f"{name}/render" if detailed else name, bool(cut.any()), subsets))
    return plans


def author_shard_materials(holder_spec, plans: list) -> None:
    """The subsets of ``plans`` under ``holder_spec`` (an ``Sdf.PrimSpec`` of the output layer):
    ``over`` the shard meshes written elsewhere, into those written here."""
    from pxr import Sdf, Vt

    T = Sdf.ValueTypeNames
    for plan in plans:
        spec = holder_spec
        for part in plan.mesh.split("/"):
            spec = spec.nameChildren.get(part) or Sdf.PrimSpec(spec, part, Sdf.SpecifierOver)
        if "subsetFamily:materialBind:familyType" not in spec.attributes:
            Sdf.AttributeSpec(spec, "subsetFamily:materialBind:familyType", T.Token,
                              Sdf.VariabilityUniform).default = "partition"
        for name, (material, faces) in plan.subsets.items():
            there = plan.had_subsets and name in ("surface", "interior")
            if name == "interior" and there:
                continue  # the same faces and material as the shard layer has
            sub = spec.nameChildren.get(name)
            if not len(faces):
                if there:
                    (sub or Sdf.PrimSpec(spec, name, Sdf.SpecifierOver)).active = False
                continue
            if sub is None:
                sub = Sdf.PrimSpec(spec, name, Sdf.SpecifierOver) if there else \
                    Sdf.PrimSpec(spec, name, Sdf.SpecifierDef, "GeomSubset")
            if not there:
                sub.SetInfo("apiSchemas", Sdf.TokenListOp.Create(prependedItems=["MaterialBindingAPI"]))
                Sdf.AttributeSpec(sub, "elementType", T.Token, Sdf.VariabilityUniform).default = "face"
                Sdf.AttributeSpec(sub, "familyName", T.Token, Sdf.VariabilityUniform).default = "materialBind"
            indices = sub.attributes.get("indices") or Sdf.AttributeSpec(sub, "indices", T.IntArray)
            indices.default = Vt.IntArray.FromNumpy(faces.astype(np.int32))
            rel = sub.relationships.get("material:binding") or Sdf.RelationshipSpec(sub, "material:binding", False)
            rel.targetPathList.explicitItems = [Sdf.Path(material)]
