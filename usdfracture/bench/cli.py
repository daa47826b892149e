"""``usdfracture bench`` argument wiring (the work is in ``usdfracture.bench.speed``)."""
from __future__ import annotations


def add_bench_command(sub) -> None:
    b = sub.add_parser("bench", help="speed and accuracy tables (CSV) and charts (PNG)")
    b.add_argument("--quick", action="store_true", help="small sizes only (under a minute)")
    b.add_argument("-o", "--out", default="bench-out", help="output directory (default bench-out)")
    b.add_argument("--repeat", type=int, default=3, help="timed repetitions per size (median reported)")
    b.set_defaults(handler=_run)


def _run(args) -> int:
    from .speed import run_fracture_bench

    run_fracture_bench(args.out, quick=args.quick, repeat=args.repeat, echo=print)
    return 0
