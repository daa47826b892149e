"""usdfracture: pre-fractured physics assets from USD, without a DCC.

    import usdfracture as uf
    fr = uf.fracture(uf.Box(), n=50, seed=0)
    fr.shards[0].points, fr.shards[0].volume, fr.shards[0].inertia
"""
from .batch import batch
from .build import build
from .geometry.clip import ClippedFracture
from .errors import FractureError, InputError, UsdFractureError
from .fracture import fracture
from .geometry.shards import SOURCE_SURFACE, ConvexFracture, Fracture, Shard, ShardFaces, ShardVertices
from .geometry.solids import Box, ConvexSolid, MeshSolid, convex_from_planes, convex_from_trimesh, solid_from_trimesh

__all__ = [
    "Box",
    "ClippedFracture",
    "ConvexFracture",
    "ConvexSolid",
    "Fracture",
    "FractureError",
    "InputError",
    "MeshSolid",
    "SOURCE_SURFACE",
    "Shard",
    "ShardFaces",
    "ShardVertices",
    "UsdFractureError",
    "batch",
    "build",
    "convex_from_planes",
    "convex_from_trimesh",
    "fracture",
    "solid_from_trimesh",
]
__version__ = "0.1.0"


def _register_schema() -> None:
    """Register the codeless UsdFractureAPI schema with OpenUSD (must happen before stages open)."""
    from importlib.resources import files

    from pxr import Plug

    Plug.Registry().RegisterPlugins(str(files("usdfracture.schemas")))


_register_schema()
