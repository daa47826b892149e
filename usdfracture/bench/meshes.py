"""Non-convex meshes: fracture time split into the mesh booleans and the rest, decomposition cost
and hull counts, and the decomposition methods' quality against time (``meshes.csv``,
``decomposition.csv``, ``decomposition.png``)."""
from __future__ import annotations

import os
import statistics
import time

import numpy as np


def torus(triangles: int):
    """A closed torus (major radius 1, minor 0.35) with about ``triangles`` triangles."""
    import trimesh

    across = max(8, int(round(np.sqrt(triangles / 4))))
    around = max(8, int(round(triangles / (2 * across))))
    u = np.linspace(0, 2 * np.pi, around, endpoint=False)
    v = np.linspace(0, 2 * np.pi, across, endpoint=False)
    uu, vv = np.meshgrid(u, v, indexing="ij")
    ring = 1.0 + 0.35 * np.cos(vv)
    pts = np.stack([ring * np.cos(uu), ring * np.sin(uu), 0.35 * np.sin(vv)], -1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(around), np.arange(across), indexing="ij")
    a, b = i * across + j, ((i + 1) % around) * across + j
    c, d = ((i + 1) % around) * across + (j + 1) % across, i * across + (j + 1) % across
    faces = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    return trimesh.Trimesh(pts, faces, process=False)


def run_mesh_bench(out_dir: str, *, quick: bool = False, repeat: int = 3, echo=print) -> list[dict]:
    from ..fracture import fracture
    from ..geometry.solids import solid_from_trimesh
    from .report import write_csv

    rows = []
    cases = [(10_000, [50, 200])] if quick else [(10_000, [50, 200, 1000]), (100_000, [50, 200, 1000])]
    for tris, counts in cases:
        solid = solid_from_trimesh(torus(tris))
        solid.manifold  # built once per mesh, not per fracture
        for n in counts:
            runs = []
            for _ in range(repeat if n * tris <= 2e7 else 1):
                t0 = time.perf_counter()
                fr = fracture(solid, n, seed=0)
                fr.volumes
                runs.append((time.perf_counter() - t0, fr.boolean_seconds))
            total, boolean = sorted(runs)[len(runs) // 2]
            t0 = time.perf_counter()
            hulls = [fr.collision_hulls(i) for i in range(len(fr))]
            t_decomp = time.perf_counter() - t0
            counts_nc = [len(h) for h, c in zip(hulls, fr.convex) if not c]
            rows.append(dict(mesh_triangles=len(solid.triangles), sites=n, shards=len(fr), fracture_s=total,
                             boolean_s=boolean, other_s=total - boolean, non_convex=len(counts_nc),
                             decomposition_s=t_decomp, hulls_mean=float(np.mean(counts_nc)) if counts_nc else 0.0,
                             hulls_max=max(counts_nc, default=0),
                             volume_error=abs(fr.volume - solid.volume) / solid.volume))
            r = rows[-1]
            echo(f"torus {r['mesh_triangles']:>6} tris, {n:>4} sites -> {r['shards']} shards: fracture {total:.3f} s "
                 f"(booleans {boolean:.3f} s, rest {total - boolean:.3f} s); {r['non_convex']} non-convex, "
                 f"decomposed in {t_decomp:.3f} s, {r['hulls_mean']:.1f} hulls each (max {r['hulls_max']})")
    write_csv(os.path.join(out_dir, "meshes.csv"), rows)
    rows_d = decomposition_study(quick=quick, echo=echo)
    write_csv(os.path.join(out_dir, "decomposition.csv"), rows_d)
    _chart(rows_d, os.path.join(out_dir, "decomposition.png"))
    return rows + rows_d


def decomposition_study(*, quick: bool = False, echo=print) -> list[dict]:
    """Own split (several tolerances), CoACD and V-HACD on the non-convex shards of a torus:
    seconds per shard, hull excess (union of hulls over the shard, 0 is exact), coverage
    (shard volume inside the hulls: 1 means nothing of the shard is left without a collider)
    and hulls per shard."""
    from ..geometry.collision import convex_pieces, hull_quality
    from ..fracture import fracture

    fr = fracture(torus(10_000), 50, seed=0)
    shards = [s for s in fr.shards if not s.convex][: 3 if quick else 40]  # V-HACD takes seconds a shard
    from ..geometry.polygons import fan_triangles_of_counts

    meshes = [(s.points, fan_triangles_of_counts(s.face_counts, s.face_indices)[0]) for s in shards]
    methods = [(f"split {tol:g}", lambda p, t, tol=tol: convex_pieces(p, t, max_excess=tol))
               for tol in (0.2, 0.1, 0.05, 0.02)]
    try:
        import coacd

        coacd.set_log_level("error")
        methods.append(("CoACD 0.05", lambda p, t: [v for v, _ in coacd.run_coacd(coacd.Mesh(p, t), threshold=0.05)]))
    except ImportError:
        echo("coacd not installed: skipped")
    try:
        import vhacdx

        methods.append(("V-HACD 8", lambda p, t: [v for v, _ in vhacdx.compute_vhacd(p, t.astype(np.uint32),
                                                                                  maxConvexHulls=8)]))
    except ImportError:
        echo("vhacdx not installed: skipped")
    rows = []
    for name, run in methods:
        times, excess, coverage, count = [], [], [], []
        for p, t in meshes:
            t0 = time.perf_counter()
            hulls = run(p, t)
            times.append(time.perf_counter() - t0)
            e, c = hull_quality(p, t, hulls)
            excess.append(e)
            coverage.append(c)
            count.append(len(hulls))
        rows.append(dict(method=name, shards=len(meshes), seconds_per_shard=statistics.median(times),
                         excess_median=float(np.median(excess)), excess_max=float(np.max(excess)),
                         coverage_min=float(np.min(coverage)), hulls_mean=float(np.mean(count))))
        r = rows[-1]
        echo(f"{name:>11}: {r['seconds_per_shard'] * 1e3:8.1f} ms/shard, excess median {r['excess_median']:.4f} "
             f"max {r['excess_max']:.4f}, coverage min {r['coverage_min']:.4f}, {r['hulls_mean']:.1f} hulls")
    return rows


def _chart(rows, path):
    from .report import figure, save

    fig, ax = figure()
    for r in rows:
        y = max(abs(r["excess_median"]), 1e-4)
        ax.scatter(r["seconds_per_shard"] * 1e3, y, s=30,
                   label=f"{r['method']}: {r['hulls_mean']:.1f} hulls, covers >= {r['coverage_min']:.1%} of the shard")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("decomposition time per shard (ms)")
    ax.set_ylabel("|median hull excess| over the shard volume")
    ax.set_title("Convex decomposition of non-convex torus shards")
    save(fig, ax, path)
