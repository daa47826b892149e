"""Build cost as a user meets it: whole ``usdfracture build`` commands (Python start-up included),
wall time (median of runs) and peak memory, glued and loose, from 1 000 to 100 000 shards, against
the targets the project holds itself to on a 2-core machine; and the bytes each shard costs."""
from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time

#: (shards, glued, target seconds, target peak MB or None) for the whole command on 2 cores
CASES = [(1000, True, 1.2, None), (10000, True, 6.0, None), (10000, False, None, None),
         (100000, False, 20.0, 2048.0), (100000, True, None, None)]
QUICK_CASES = [(1000, True, 1.2, None), (10000, True, 6.0, None)]
QUIET_VOROPP_10K_S = "0.13-0.15"  #: voro++'s time for 10 000 cells on this machine when quiet (DESIGN.md)


def run_command(args: list, poll: float = 0.02) -> tuple[float, float]:
    """(wall seconds, peak resident MB) of one command: the largest ``VmHWM`` of its process and
    of the worker processes it starts, each counted alone, read every ``poll`` seconds until it
    ends (``ru_maxrss`` would carry this process's own peak over the fork)."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL)
    peak = 0.0
    while proc.poll() is None:
        peak = max(peak, *(_high_water_mb(pid) for pid in _process_tree(proc.pid)))
        time.sleep(poll)
    wall = time.perf_counter() - t0
    if proc.returncode:
        raise subprocess.CalledProcessError(proc.returncode, args)
    return wall, peak


def _process_tree(pid: int) -> list[int]:
    """``pid`` and its descendants (from /proc)."""
    found, todo = [], [pid]
    while todo:
        p = todo.pop()
        found.append(p)
        try:
            for task in os.listdir(f"/proc/{p}/task"):
                with open(f"/proc/{p}/task/{task}/children") as f:
                    todo += [int(c) for c in f.read().split()]
        except OSError:
            continue
    return found


def _high_water_mb(pid: int) -> float:
    """A process's peak resident memory so far (MB), 0 when it is gone."""
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmHWM"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return 0.0


def run_authoring_bench(out_dir: str, *, quick: bool = False, repeat: int = 3, echo=print) -> list[dict]:
    from ..geometry.delaunay import resolve_engine
    from .report import concrete_cube, write_csv

    from .speed import unit_cube_sites
    from .voropp import anchor_binary, time_voropp

    rows = []
    voropp, _ = anchor_binary()
    machine = time_voropp(voropp, unit_cube_sites(10000), 5)[0] if voropp else None
    if machine is not None:  # the targets hold for a quiet machine: say how fast this one is now
        echo(f"machine now: voro++ C++ takes {machine:.3f} s for 10 000 cells (quiet: {QUIET_VOROPP_10K_S} s)")
    with tempfile.TemporaryDirectory() as tmp:
        example = concrete_cube(tmp)
        for n, glued, target_s, target_mb in QUICK_CASES if quick else CASES:
            out = os.path.join(tmp, f"c{n}{'g' if glued else 'l'}.usdc")
            args = [sys.executable, "-m", "usdfracture", "build", example, "-n", str(n), "-q", "-o", out]
            if not glued:
                args.append("--no-glue")
            runs = [run_command(args) for _ in range(repeat if n < 100000 else 1)]
            folder_bytes = sum(os.path.getsize(os.path.join(tmp, f)) for f in os.listdir(tmp)
                               if f.startswith(os.path.splitext(os.path.basename(out))[0] + "."))
            row = dict(shards=n, glued=glued, seconds=statistics.median(w for w, _ in runs),
                       runs=len(runs), peak_mb=max(m for _, m in runs), bytes_per_shard=folder_bytes / n,
                       target_s=target_s, target_peak_mb=target_mb, voropp_10k_s=machine, delaunay=resolve_engine())
            row["meets_target"] = (target_s is None or row["seconds"] <= target_s) and (
                target_mb is None or row["peak_mb"] <= target_mb)
            rows.append(row)
            target = f"  target {target_s:g} s" if target_s else ""
            target += f", {target_mb:.0f} MB" if target_mb else ""
            echo(f"build -n {n:>6} {'glued' if glued else 'loose'}: {row['seconds']:6.2f} s (median of {len(runs)}), "
                 f"peak {row['peak_mb']:6.0f} MB, {row['bytes_per_shard']:6.0f} bytes/shard{target}"
                 + ("" if target_s is None else ("  ok" if row["meets_target"] else "  MISSED")))
    write_csv(os.path.join(out_dir, "authoring.csv"), rows)
    return rows
