"""Accuracy against time: tessellation level of curved sources (chord and volume error against the
analytic solid) against build time, and the stored stage's crack width and volume error."""
from __future__ import annotations

import math
import os
import tempfile
import time

import numpy as np

from .report import figure, save, write_csv


def stored_crack_width(path: str) -> float:
    """Largest distance between a cut-face vertex of a shard and the plane of the matching face of
    its neighbour (the face on the same plane, facing the other way), from the stored float32
    points of the stage: 0 up to float32 rounding when neighbours share their face exactly."""
    from pxr import Usd, UsdGeom, UsdPhysics
    from scipy.spatial import cKDTree

    stage = Usd.Stage.Open(path)
    faces, planes = [], []
    for prim in stage.Traverse():
        if not (prim.IsA(UsdGeom.Mesh) and prim.HasAPI(UsdPhysics.RigidBodyAPI)):
            continue
        mesh = UsdGeom.Mesh(prim)
        pts = np.asarray(mesh.GetPointsAttr().Get(), float)
        counts = np.asarray(mesh.GetFaceVertexCountsAttr().Get())
        idx = np.asarray(mesh.GetFaceVertexIndicesAttr().Get())
        for f in np.split(idx, np.cumsum(counts)[:-1]):
            p = pts[f]
            n = np.cross(p, np.roll(p, -1, axis=0)).sum(axis=0)
            n /= np.linalg.norm(n)
            faces.append(p)
            planes.append(np.r_[n, n @ p.mean(axis=0)])
    planes = np.array(planes)
    size = float(np.ptp(np.vstack(faces), axis=0).max())
    scaled = planes * np.r_[1.0, 1.0, 1.0, 1.0 / size]
    dist, match = cKDTree(scaled).query(-scaled, k=1)
    worst = 0.0
    for i in np.flatnonzero(dist < 1e-4):  # faces that have a twin facing the other way
        n, d = planes[match[i], :3], planes[match[i], 3]
        worst = max(worst, float(np.abs(faces[i] @ n - d).max()))
    return worst


def run_accuracy_bench(out_dir: str, *, quick: bool = False, repeat: int = 1, echo=print) -> list[dict]:
    from pxr import Usd, UsdGeom

    from .. import build
    from ..usd.info import stage_info

    resolutions = [8, 16, 32] if quick else [8, 16, 32, 64, 128]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        src = os.path.join(tmp, "sphere.usda")
        stage = Usd.Stage.CreateNew(src)
        UsdGeom.SetStageUpAxis(stage, "Z")
        UsdGeom.SetStageMetersPerUnit(stage, 1.0)
        world = UsdGeom.Xform.Define(stage, "/World")
        stage.SetDefaultPrim(world.GetPrim())
        UsdGeom.Sphere.Define(stage, "/World/Sphere").CreateRadiusAttr(0.5)
        stage.Save()
        exact = 4.0 / 3.0 * math.pi * 0.125
        for res in resolutions:
            out = os.path.join(tmp, f"s{res}.usdc")
            t0 = time.perf_counter()
            summary = build(src, 50, out=out, resolution=res)
            seconds = time.perf_counter() - t0
            info = stage_info(out)["/World/Sphere_fractured"]
            row = dict(source="sphere r=0.5", resolution=res, build_s=seconds, chord_error=summary["chord_error"],
                       volume_error_vs_analytic=abs(info["volume"] - exact) / exact,
                       volume_error_vs_tessellation=info["volume_error"], crack_width=stored_crack_width(out))
            rows.append(row)
            echo(f"sphere resolution {res:4d}: build {seconds:.3f} s, chord error {row['chord_error']:.2e} m, "
                 f"volume error vs analytic {row['volume_error_vs_analytic']:.2e}, vs its tessellation "
                 f"{row['volume_error_vs_tessellation']:.1e}, stored crack width {row['crack_width']:.1e} m")
    write_csv(os.path.join(out_dir, "accuracy.csv"), rows)
    _chart(os.path.join(out_dir, "accuracy.png"), rows)
    return rows


def _chart(path: str, rows: list[dict]) -> None:
    fig, ax = figure()
    t = [r["build_s"] for r in rows]
    ax.loglog(t, [r["volume_error_vs_analytic"] for r in rows], "o-", label="volume error vs the analytic sphere")
    ax.loglog(t, [r["chord_error"] / 0.5 for r in rows], "s--", label="chord error / radius")
    floor = [max(r["volume_error_vs_tessellation"], 1e-17) for r in rows]
    ax.loglog(t, floor, "^:", label="shard volumes vs the tessellated solid (stored float32)")
    for r in rows:
        ax.annotate(str(r["resolution"]), (r["build_s"], r["volume_error_vs_analytic"]), fontsize=7,
                    xytext=(3, 3), textcoords="offset points")
    ax.set_xlabel("build time, 50 shards [s] (labels: --resolution)")
    ax.set_ylabel("relative error")
    save(fig, ax, path, legend_size=7)
