"""Fracture speed against voro++ in the same run: its C++ library (built -O3 -march=native from its
own sources, ``voropp``) and its Python wrapper pyvoro, when each is there.

Times ``fracture`` (cells with vertices and faces, plus their volumes) for N random sites in a unit
cube and the same sites through the anchors, and reports medians (voro++ C++: best of the same
count of runs), ratios and the volume error; with TetGen installed, Qhull too (``delaunay``). Peak
memory of the largest size is measured in a fresh process.
"""
from __future__ import annotations

import os
import statistics
import subprocess
import sys
import time

import numpy as np

from .report import figure, save, write_csv

#: the source report's Bullet-demo reimplementation, another machine, seconds
REPORT_REFERENCE = {10: 0.007, 100: 0.528, 1000: 10.614, 2000: 26.429}


def unit_cube_sites(n: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).random((n, 3))


def time_ours(sites: np.ndarray, engine: str = "auto") -> tuple[float, float]:
    """(seconds, relative volume error) of one fracture of the unit cube with these sites, by the
    Delaunay ``engine`` (``delaunay.resolve_engine``)."""
    from ..fracture import fracture
    from ..geometry.solids import Box

    box = Box(center=(0.5, 0.5, 0.5))
    t0 = time.perf_counter()
    fr = fracture(box, sites=sites, engine=engine)
    volume = fr.volumes.sum()
    return time.perf_counter() - t0, abs(volume - 1.0)


def time_pyvoro(sites: np.ndarray):
    """(seconds, relative volume error) through pyvoro, or None when it is not installed. Run in a
    process of its own: its cells are Python dicts, and at 100 000 cells the memory they took
    (docs/benchmarks.md) is not given back, which would starve every later benchmark of the run."""
    import importlib.util
    import subprocess
    import sys
    import tempfile

    if importlib.util.find_spec("pyvoro") is None:
        return None
    code = ("import sys, time, numpy as np, pyvoro; pts = np.load(sys.argv[1]).tolist();"
            "spacing = 2.0 * len(pts) ** (-1.0 / 3.0); t0 = time.perf_counter();"
            "cells = pyvoro.compute_voronoi(pts, [[0.0, 1.0]] * 3, spacing); dt = time.perf_counter() - t0;"
            "print(dt, abs(sum(c['volume'] for c in cells) - 1.0))")
    with tempfile.NamedTemporaryFile(suffix=".npy") as f:
        np.save(f.name, sites)
        out = subprocess.run([sys.executable, "-c", code, f.name], capture_output=True, text=True, check=True)
    seconds, error = out.stdout.split()
    return float(seconds), float(error)


def peak_memory_mb(n: int) -> float:
    """Peak resident memory (MB) of a fresh Python process that fractures n sites."""
    # VmHWM belongs to the new process image (ru_maxrss would carry the parent's peak over exec)
    code = (
        "import numpy as np, usdfracture as uf;"
        f"fr = uf.fracture(uf.Box(center=(.5,.5,.5)), sites=np.random.default_rng(0).random(({n}, 3)));"
        "fr.volumes;"
        "print([l.split()[1] for l in open('/proc/self/status') if l.startswith('VmHWM')][0])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return int(out.stdout.strip().splitlines()[-1]) / 1024.0


def run_fracture_bench(out_dir: str, *, quick: bool = False, repeat: int = 3, echo=print) -> list[dict]:
    """Time ours and the anchors for each size, write ``fracture_speed.csv`` and a chart (time and
    ratio to voro++ against N), return the rows."""
    from ..geometry.delaunay import resolve_engine
    from .voropp import anchor_binary, time_voropp

    os.makedirs(out_dir, exist_ok=True)
    engine = resolve_engine()
    sizes = [10, 100, 1000, 10000] if quick else [10, 100, 1000, 10000, 100000]
    voropp, why = anchor_binary()
    if voropp is None:
        echo(f"voro++ C++ anchor not run: {why}")
    rows = []
    time_ours(unit_cube_sites(100))  # warm imports
    for n in sizes:
        sites = unit_cube_sites(n)
        # rounds of ours (best of `repeat`) then voro++ (best of `repeat`), alternated, so that both
        # sides of each ratio see the machine in the same minute; the ratio is the rounds' median
        ours, anchor, ratios = [], [], []
        for _ in range(repeat if voropp is not None else 1):
            runs = [time_ours(sites) for _ in range(repeat)]
            ours += runs
            if voropp is not None:
                seconds, volume = time_voropp(voropp, sites, repeat)
                anchor.append(seconds)
                ratios.append(min(t for t, _ in runs) / seconds)
        row = dict(n=n, engine=engine, ours_s=statistics.median(t for t, _ in ours),
                   ours_best_s=min(t for t, _ in ours), ours_volume_error=ours[0][1])
        if engine != "qhull":
            row["ours_qhull_s"] = statistics.median(time_ours(sites, "qhull")[0] for _ in range(repeat))
        if voropp is not None:
            row.update(voropp_cpp_s=min(anchor), voropp_cpp_volume_error=abs(volume - 1.0),
                       ours_over_voropp_cpp=statistics.median(ratios), ratio_rounds=len(ratios))
            if "ours_qhull_s" in row:
                row["ours_qhull_over_voropp_cpp"] = row["ours_qhull_s"] / row["voropp_cpp_s"]
        voro = [time_pyvoro(sites) for _ in range(1 if n >= 100000 else repeat)]
        if voro[0] is not None:
            row["pyvoro_s"] = statistics.median(t for t, _ in voro)
            row["pyvoro_volume_error"] = voro[0][1]
            row["pyvoro_over_ours"] = row["pyvoro_s"] / row["ours_s"]
        rows.append(row)
        echo(_format_row(row))
    if not quick:
        rows[-1]["peak_memory_mb"] = peak_memory_mb(sizes[-1])
        echo(f"peak memory for {sizes[-1]} cells: {rows[-1]['peak_memory_mb']:.0f} MB")
    write_csv(os.path.join(out_dir, "fracture_speed.csv"), rows)
    _chart(os.path.join(out_dir, "fracture_speed.png"), rows)
    return rows


def _format_row(row: dict) -> str:
    s = f"N={row['n']:>6}  usdfracture ({row['engine']}) {row['ours_s']:8.4f} s (best {row['ours_best_s']:.4f}, " \
        f"vol err {row['ours_volume_error']:.1e})"
    if "ours_qhull_s" in row:
        s += f"  with qhull {row['ours_qhull_s']:8.4f} s"
    if "voropp_cpp_s" in row:
        s += (f"  voro++ C++ {row['voropp_cpp_s']:8.4f} s  ours/voro++ {row['ours_over_voropp_cpp']:5.2f}x"
              f" (median of {row['ratio_rounds']} alternated rounds)")
    if "pyvoro_s" in row:
        s += f"  pyvoro {row['pyvoro_s']:8.4f} s  pyvoro/ours {row['pyvoro_over_ours']:6.2f}x"
    return s


def _chart(path: str, rows: list[dict]) -> None:
    fig, (ax, ratio) = figure(10.0, 4.2, ncols=2)
    n = [r["n"] for r in rows]
    ax.loglog(n, [r["ours_s"] for r in rows], "o-", label=f"usdfracture, {rows[0]['engine']} (this run, median)")
    if all("ours_qhull_s" in r for r in rows):
        ax.loglog(n, [r["ours_qhull_s"] for r in rows], "o:", label="usdfracture, qhull (this run, median)")
    with_cpp = [r for r in rows if "voropp_cpp_s" in r]
    if with_cpp:
        ax.loglog([r["n"] for r in with_cpp], [r["voropp_cpp_s"] for r in with_cpp], "k^--",
                  label="voro++ C++ -O3 (this run, best)")
        ratio.loglog([r["n"] for r in with_cpp], [r["ours_over_voropp_cpp"] for r in with_cpp], "o-",
                     label=f"usdfracture, {rows[0]['engine']} / voro++ (best of runs)")
        if all("ours_qhull_over_voropp_cpp" in r for r in with_cpp):
            ratio.loglog([r["n"] for r in with_cpp], [r["ours_qhull_over_voropp_cpp"] for r in with_cpp], "o:",
                         label="usdfracture, qhull / voro++ (median)")
        ratio.axhline(1.5, color="gray", linestyle=":", label="1.5x")
    if all("pyvoro_s" in r for r in rows):
        ax.loglog(n, [r["pyvoro_s"] for r in rows], "s-", label="voro++ via pyvoro (this run)")
    rep = sorted(REPORT_REFERENCE.items())
    ax.loglog(*zip(*rep), "x:", color="gray", label="source report (other machine)")
    ax.set_xlabel("cells N (random sites, unit cube)")
    ax.set_ylabel("time to cells + volumes [s]")
    ratio.set_xlabel("cells N")
    ratio.set_ylabel("time ratio to voro++ C++")
    save(fig, (ax, ratio), path, legend_size=8)
