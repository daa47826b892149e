"""``usdfracture preview``: an exploded view of fractured stages as a PNG, headless (matplotlib's
Agg), the same bytes for the same stage. Each shard's render mesh is moved out from the asset's
centre; faces on the source's surface and cut faces get different colours, shaded by one light; or
(``by="chunk"``, fracture levels) each chunk a colour of its own, moved out as one."""
from __future__ import annotations

import numpy as np

from ..errors import InputError

SURFACE_RGB = np.array([0.74, 0.72, 0.68])
INTERIOR_RGB = np.array([0.85, 0.42, 0.26])
LIGHT = np.array([0.35, -0.55, 0.76]) / np.linalg.norm([0.35, -0.55, 0.76])
MAX_FACES = 400_000  #: more faces than this make matplotlib too slow to be worth waiting for


def shard_polygons(path: str):
    """[(points (k, 3) world, counts (f,), indices, is_cut (f,) bool, group)] of every shard's
    render mesh in the stage at ``path``, z up (a y-up stage is turned); group: the path of the
    chunk it is in (fracture levels), else its own."""
    from pxr import Usd, UsdGeom

    from .info import fracture_roots, is_chunk, shard_meshes
    from .source import open_usd

    stage = open_usd(path)
    roots = fracture_roots(stage)
    if not roots:
        raise InputError(f"{path}: no fracture in this stage (no prim with UsdFractureAPI)")
    y_up = UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.y
    shards = []
    for root in roots:
        for body, mesh_prim in shard_meshes(root):
            mesh = UsdGeom.Mesh(mesh_prim)
            xf = np.array(UsdGeom.Xformable(mesh_prim).ComputeLocalToWorldTransform(Usd.TimeCode.Default()))
            points = np.asarray(mesh.GetPointsAttr().Get(), float) @ xf[:3, :3] + xf[3, :3]
            if y_up:
                points = points[:, [0, 2, 1]] * np.array([1.0, -1.0, 1.0])
            counts = np.asarray(mesh.GetFaceVertexCountsAttr().Get())
            indices = np.asarray(mesh.GetFaceVertexIndicesAttr().Get())
            chunk = next((p for p in _ancestors(mesh_prim) if is_chunk(p)), mesh_prim)
            shards.append((points, counts, indices, _cut_faces(mesh_prim, len(counts)), str(chunk.GetPath())))
    return shards


def _ancestors(prim) -> list:
    out = []
    while prim and not prim.IsPseudoRoot():
        out.append(prim)
        prim = prim.GetParent()
    return out


def _cut_faces(mesh_prim, n_faces: int) -> np.ndarray:
    """(f,) bool: the faces bound to the interior material (the whole mesh, or its subset)."""
    from pxr import UsdGeom, UsdShade

    cut = np.zeros(n_faces, bool)
    for subset in UsdGeom.Subset.GetAllGeomSubsets(UsdGeom.Imageable(mesh_prim)):
        if subset.GetPrim().GetName() == "interior":
            cut[np.asarray(subset.GetIndicesAttr().Get(), int)] = True
            return cut
    material, _ = UsdShade.MaterialBindingAPI(mesh_prim).ComputeBoundMaterial()
    if material and "interior" in material.GetPrim().GetName().lower():
        cut[:] = True
    return cut


BY = ("material", "chunk")  #: what a preview colours shards by


def preview(stages: list[str], out: str, *, explode: float = 0.35, elevation: float = 22.0,
            azimuth: float = -55.0, dpi: int = 110, by: str = "material") -> str:
    """Draw ``stages`` side by side, each shard moved out by ``explode`` times its centre's distance
    from the asset's centre, into the PNG ``out``; returns ``out``. by: ``material`` (surface and
    cut faces) or ``chunk`` (a colour per chunk, each chunk moved out as one)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    if not out.lower().endswith(".png"):
        raise InputError(f"-o {out}: the preview is a .png")
    if explode < 0 or not np.isfinite(explode):
        raise InputError(f"--explode must be a number of at least 0, got {explode}")
    if by not in BY:
        raise InputError(f"--by must be one of {', '.join(BY)}, got {by!r}")
    drawn = [shard_polygons(p) for p in stages]
    faces = sum(len(s[1]) for shards in drawn for s in shards)
    if faces > MAX_FACES:
        raise InputError(f"{faces} faces to draw: the preview draws at most {MAX_FACES}")
    fig = plt.figure(figsize=(4.2 * len(stages), 4.2), dpi=dpi)
    for k, (path, shards) in enumerate(zip(stages, drawn)):
        ax = fig.add_subplot(1, len(stages), k + 1, projection="3d")
        polygons, colours, lo, hi = _exploded(shards, explode, by == "chunk")
        ax.add_collection3d(Poly3DCollection(polygons, facecolors=colours, edgecolors="none", linewidths=0))
        centre, half = (lo + hi) / 2, float(np.max(hi - lo)) / 2 or 1.0
        for axis, c in zip("xyz", centre):
            getattr(ax, f"set_{axis}lim")(c - half, c + half)
        ax.set_box_aspect((1, 1, 1))
        ax.view_init(elev=elevation, azim=azimuth)
        ax.set_axis_off()
        groups = len({s[4] for s in shards})
        chunks = f" in {groups} chunks" if by == "chunk" and groups < len(shards) else ""
        ax.set_title(f"{_name(path)}: {len(shards)} shards{chunks}", fontsize=9)
    fig.subplots_adjust(left=0, right=1, bottom=0, top=0.92, wspace=0)
    fig.savefig(out, dpi=dpi, metadata={"Software": None})
    plt.close(fig)
    return out


def _name(path: str) -> str:
    import os

    return os.path.basename(path)


def _exploded(shards, explode: float, by_chunk: bool = False):
    """(polygons [(k, 3)], colours (f, 4), lower and upper corner of what is drawn); by_chunk: each
    chunk (``shard_polygons``' group) moved out from its centre and drawn in a colour of its own."""
    centres = np.array([p.mean(axis=0) for p, *_ in shards])
    middle = centres.mean(axis=0)
    if by_chunk:
        groups = {g: k for k, g in enumerate(dict.fromkeys(s[4] for s in shards))}
        label = np.array([groups[s[4]] for s in shards])
        mean = np.array([centres[label == k].mean(axis=0) for k in range(len(groups))])
        centres = mean[label]
        palette = _palette(len(groups))
    polygons, colours = [], []
    for k, ((points, counts, indices, cut, _), centre) in enumerate(zip(shards, centres)):
        moved = points + explode * (centre - middle)
        starts = np.r_[0, np.cumsum(counts)]
        for f in range(len(counts)):
            polygons.append(moved[indices[starts[f] : starts[f + 1]]])
        normal = _newell(moved, counts, indices)
        light = 0.35 + 0.65 * np.clip(normal @ LIGHT, 0.0, 1.0)
        surface = palette[label[k]] if by_chunk else SURFACE_RGB
        rgb = np.where(cut[:, None], INTERIOR_RGB if not by_chunk else 0.6 * surface, surface) * light[:, None]
        colours.append(np.column_stack([rgb, np.ones(len(rgb))]))
    everything = np.vstack(polygons)
    return polygons, np.vstack(colours), everything.min(axis=0), everything.max(axis=0)


def _newell(points: np.ndarray, counts: np.ndarray, indices: np.ndarray) -> np.ndarray:
    """(f, 3) unit normals of polygon faces (Newell's method)."""
    from ..geometry.polygons import unit_normals

    return unit_normals(points, np.r_[0, np.cumsum(counts)], indices)


def _palette(count: int) -> np.ndarray:
    """(count, 3) RGB colours spread round the hue circle (golden-angle steps), mid saturation."""
    import colorsys

    return np.array([colorsys.hsv_to_rgb((0.61803398875 * k) % 1.0, 0.55, 0.9) for k in range(count)])
