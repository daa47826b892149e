"""``usdfracture bench`` argument wiring; each section is a module of its own (``SECTIONS``)."""
from __future__ import annotations


def add_bench_command(sub) -> None:
    b = sub.add_parser("bench", help="speed and accuracy tables (CSV) and charts (PNG)")
    b.add_argument("--quick", action="store_true", help="small sizes only (under a minute)")
    b.add_argument("-o", "--out", default="bench-out", help="output directory (default bench-out)")
    b.add_argument("--repeat", type=int, default=3, help="timed repetitions per size (median reported)")
    b.add_argument("--only", choices=SECTIONS, action="append", help="run only these sections (repeatable)")
    b.add_argument("-q", "--quiet", action="store_true", help="no progress line (the tables are still printed)")
    b.set_defaults(handler=_run)


SECTIONS = ("fracture", "accuracy", "authoring", "loader", "stability", "meshes", "glue", "mechanics", "batch", "detail",
            "engines", "scale", "levels")


def _run(args) -> int:
    import inspect
    import os
    import time

    from ..errors import InputError
    from ..progress import line

    if args.repeat < 1:
        raise InputError("--repeat must be at least 1")
    os.makedirs(args.out, exist_ok=True)
    started = time.perf_counter()
    for section in args.only or SECTIONS:
        print(f"== {section}")
        t0 = time.perf_counter()
        if section == "fracture":
            from .speed import run_fracture_bench as run
        elif section == "accuracy":
            from .accuracy import run_accuracy_bench as run
        elif section == "authoring":
            from .authoring import run_authoring_bench as run
        elif section == "loader":
            from .loader import run_loader_bench as run
        elif section == "meshes":
            from .meshes import run_mesh_bench as run
        elif section == "glue":
            from .glue import run_glue_bench as run
        elif section == "mechanics":
            from .mechanics import run_mechanics_bench as run
        elif section == "batch":
            from .batch import run_batch_bench as run
        elif section == "detail":
            from .detail import run_detail_bench as run
        elif section == "engines":
            from .engines import run_engines_bench as run
        elif section == "scale":
            from .scale import run_scale_bench as run
        elif section == "levels":
            from .levels import run_levels_bench as run
        else:
            from .stability import run_stability_bench as run
        bar = line(not args.quiet and "progress" in inspect.signature(run).parameters, f"bench {section}")
        try:
            run(args.out, quick=args.quick, repeat=args.repeat, echo=print, **({"progress": bar} if bar else {}))
        finally:
            if bar is not None:
                bar.close()
        print(f"   ({section}: {time.perf_counter() - t0:.1f} s)")
    print(f"bench done in {time.perf_counter() - started:.1f} s")
    return 0
