"""Build cost: the whole ``usdfracture build -n 50`` command (wall, with Python start-up) and
authoring time against fracture time for large N (``.usdc``)."""
from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time


def run_authoring_bench(out_dir: str, *, quick: bool = False, repeat: int = 3, echo=print) -> list[dict]:
    from ..author import write_stage
    from ..fracture import fracture
    from ..source import load_source

    from .report import concrete_cube

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        example = concrete_cube(tmp)
        walls = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "usdfracture", "build", example, "-n", "50", "-q",
                            "-o", os.path.join(tmp, "c50.usda")], check=True)
            walls.append(time.perf_counter() - t0)
        rows.append(dict(case="build -n 50 (whole command)", n=50, seconds=statistics.median(walls)))
        echo(f"usdfracture build -n 50: {rows[-1]['seconds']:.3f} s wall (median of {repeat})")
        source = load_source(example)
        for n in ([1000, 10000] if quick else [1000, 10000, 100000]):
            t0 = time.perf_counter()
            fr = fracture(source.solid, n, seed=0)
            fr.volumes
            t_fracture = time.perf_counter() - t0
            out = os.path.join(tmp, f"c{n}.usdc")
            t0 = time.perf_counter()
            write_stage(source, fr, out)
            t_author = time.perf_counter() - t0
            rows.append(dict(case="fracture + author (.usdc)", n=n, fracture_s=t_fracture, author_s=t_author,
                             author_over_fracture=t_author / t_fracture, bytes_per_shard=os.path.getsize(out) / n))
            echo(f"N={n:>6}: fracture {t_fracture:.3f} s, author {t_author:.3f} s "
                 f"({t_author / t_fracture:.1f}x), {os.path.getsize(out) / n:.0f} bytes/shard")
    from .report import write_csv

    write_csv(os.path.join(out_dir, "authoring.csv"), rows)
    return rows
