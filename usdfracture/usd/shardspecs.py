"""A run of shards to write (``ShardBlock``: everything their specs need, from plain arrays) and where
they go (``ShardParent``); ``shardcrate`` writes a block into a crate layer of its own, ``SHARDS_PER_LAYER``
shards to a layer, several layers side by side on worker processes.

OpenUSD's crate writer gets slower per spec as a layer grows and writes one layer on one core, so
layers of ``SHARDS_PER_LAYER`` shards save faster than one large layer and are written side by side
on every core (figures: docs/benchmarks.md). A ``ShardBlock`` holds what
the specs of a run of shards need and pickles small, so a worker needs nothing else.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .meshdata import MeshData

SHARDS_PER_LAYER = 10_000  #: a fracture with more shards writes them in layers of this many


@dataclass(frozen=True)
class ShardBlock:
    """Shards ``first`` .. ``first + len(names) - 1`` of a pattern. k shards.

    data: their ``MeshData`` (``MeshData.block``); mass (k,), com (k, 3), moments (k, 3), quats (k, 4)
    (w, x, y, z): mass properties in stage units; convex (k,) bool; hulls: {shard in block: (points
    (h, 3) float32, counts (c,) int32)} of the shards that are not convex; interior, surface,
    physics: material paths (physics None: no physics material); collider: the ``MeshData`` of
    the planar cells of a detailed fracture (None: each shard's Mesh is its own collider); chunks:
    (k,) the name of the chunk ``Xform`` each shard goes under (None: straight under the holder),
    whose rigid body it is a piece of unless a variant makes the shard its own (``ShardKind.body``
    False: no body APIs or mass here)."""

    first: int
    names: list
    data: MeshData
    mass: np.ndarray
    com: np.ndarray
    moments: np.ndarray
    quats: np.ndarray
    convex: np.ndarray
    hulls: dict
    interior: str
    surface: str
    physics: str | None
    collider: MeshData | None = None
    chunks: tuple | None = None


@dataclass(frozen=True)
class ShardParent:
    """Where shards go: under prim ``path``, or into variant ``variant`` of its ``variant_set``."""

    path: str
    variant_set: str | None = None
    variant: str | None = None


def parent_spec_in(layer, holder: ShardParent):
    """The prim spec shards go under in ``layer``: ``over`` prims down to the holder (and its variant)."""
    from pxr import Sdf

    spec = Sdf.CreatePrimInLayer(layer, Sdf.Path(holder.path))
    if holder.variant_set is None:
        return spec
    vset = spec.variantSets.get(holder.variant_set) or Sdf.VariantSetSpec(spec, holder.variant_set)
    variant = vset.variants.get(holder.variant) or Sdf.VariantSpec(vset, holder.variant)
    return variant.primSpec
