"""Accuracy against time: tessellation level of curved sources (chord and volume error against the
analytic solid) against build time, and the stored stage's crack width and volume error."""
from __future__ import annotations

import math
import os
import tempfile
import time

import numpy as np


def stored_crack_width(path: str, match: float = 1e-6) -> float:
    """Largest gap between a shard's vertex and its twin in a touching shard, from the stored float32
    points: twins are vertices closer than ``match`` times the asset's size (the contract's crack
    limit); the result is 0 when shared faces store the same numbers."""
    from pxr import Usd, UsdGeom, UsdPhysics
    from scipy.spatial import cKDTree

    stage = Usd.Stage.Open(path)
    shards = [p for p in stage.Traverse() if p.IsA(UsdGeom.Mesh) and p.HasAPI(UsdPhysics.RigidBodyAPI)]
    pts = [np.asarray(UsdGeom.Mesh(p).GetPointsAttr().Get(), float) for p in shards]
    trees = [cKDTree(p) for p in pts]
    lo = np.array([p.min(0) for p in pts])
    hi = np.array([p.max(0) for p in pts])
    size = float(np.linalg.norm(hi.max(0) - lo.min(0)))
    worst = 0.0
    for i, p in enumerate(pts):
        touching = np.flatnonzero(np.all((lo <= hi[i] + 1e-6 * size) & (hi >= lo[i] - 1e-6 * size), axis=1))
        for j in touching:
            if j == i:
                continue
            d, _ = trees[j].query(p, distance_upper_bound=match * size)
            near = d[np.isfinite(d)]
            if len(near):
                worst = max(worst, float(near.max()))
    return worst


def run_accuracy_bench(out_dir: str, *, quick: bool = False, repeat: int = 1, echo=print) -> list[dict]:
    from pxr import Usd, UsdGeom

    from .. import build
    from ..info import stage_info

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
    from .speed import _write_csv

    _write_csv(os.path.join(out_dir, "accuracy.csv"), rows)
    _chart(os.path.join(out_dir, "accuracy.png"), rows)
    return rows


def _chart(path: str, rows: list[dict]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4.2), dpi=120)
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
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, metadata={"Software": None})
    plt.close(fig)
