"""``usdfracture`` command line: thin subcommands over the library; the only place that prints and exits.

Exit codes: 0 ok, 1 the work failed, 2 bad input or usage. Errors are one line on stderr; ``--debug``
shows the traceback.
"""
from __future__ import annotations

import argparse
import json
import os
import sys

from .bullet.loader import GLUE_MODELS
from .bullet.simulate import DEFAULT_FPS
from .mechanics.presets import MATERIALS
from .usd.levelstage import CHUNKS, SHARDS

LEVELS = (CHUNKS, SHARDS)  #: the fractureLevel variants --level picks
MATERIAL_NAMES = tuple(MATERIALS)
from . import __version__
from .errors import InputError, UsdFractureError

GLUE_HELP = ("fixed joints as: cluster (an intact piece is one body; bonds break from the loads it carries; "
             "default), joints (one constraint per joint: slow), none (ignored: loose bodies)")

ENGINES = ("bullet", "physx")
ENGINE_HELP = ("bullet: PyBullet with the glue model (default); physx: NVIDIA PhysX on the CPU, the stage as written, "
               "its own joints (pip install 'usdfracture[physx]')")


class _Parser(argparse.ArgumentParser):
    """argparse that reports usage errors as one line and exit code 2."""

    def error(self, message):
        raise InputError(f"{self.prog}: {message} (see {self.prog} --help)")


def _triple(text: str):
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected X,Y,Z numbers, got {text!r}") from None
    if len(values) != 3:
        raise argparse.ArgumentTypeError(f"expected three comma-separated numbers X,Y,Z, got {text!r}")
    return values


def _progress(enabled: bool, label: str):
    """A progress line on stderr when ``enabled`` and stderr is a terminal, else None
    (``progress.line``); close it with ``_closing``."""
    from .progress import line

    return line(enabled, label)


class _closing:
    """``with _closing(bar):`` ends a progress line (or None) however the command ends."""

    def __init__(self, bar):
        self.bar = bar

    def __enter__(self):
        return self.bar

    def __exit__(self, *exc):
        if self.bar is not None:
            self.bar.close()


def add_build_options(b) -> None:
    """The options of ``build`` on parser ``b`` (all but the source and the output). Defaults, in
    the parser and in the help text, are ``options.BuildOptions``' and the glue constants' own."""
    from .mechanics.bonds import COMPRESSIVE_RATIO, DEFAULT_TENSILE_PA, SHEAR_RATIO
    from .geometry.delaunay import ENGINES as DELAUNAY_ENGINES
    from .options import DEFAULT_DENSITY_SI, SITE_METHODS, BuildOptions

    d = BuildOptions()
    b.add_argument("-n", type=int, default=d.n, help="number of shards (default %(default)s)")
    b.add_argument("--seed", type=int, default=d.seed, help="seed of the site distribution (default %(default)s)")
    b.add_argument("--noise", type=float, default=d.noise, metavar="AMPLITUDE",
                   help="rough cut faces: largest displacement as a fraction of the typical shard size "
                        "(e.g. 0.1; default %(default)g: planar cuts); colliders stay the planar cells")
    b.add_argument("--noise-frequency", type=float, default=d.noise_frequency, metavar="F",
                   help="bumps per shard size of the first noise octave (default %(default)g)")
    b.add_argument("--noise-octaves", type=int, default=d.noise_octaves, metavar="K",
                   help="noise octaves (default %(default)s)")
    b.add_argument("--noise-roughness", type=float, default=d.noise_roughness, metavar="G",
                   help="amplitude gain per octave (default %(default)g)")
    b.add_argument("--noise-resolution", type=float, default=d.noise_resolution, metavar="FRACTION",
                   help="edge length of the refined cut faces, fraction of the shard size (default %(default)g)")
    b.add_argument("--variants", type=int, default=d.variants, metavar="K",
                   help="K fracture patterns (seeds SEED..SEED+K-1) in one stage, as the variant set 'pattern'")
    b.add_argument("--prim", help="the solid prim to fracture (default: the only one under the default prim)")
    b.add_argument("--method", "--sites", dest="method", choices=SITE_METHODS, default=d.method,
                   help="site distribution (default %(default)s)")
    b.add_argument("--impact", type=_triple, metavar="X,Y,Z",
                   help="impact point for --method impact or glass (glass: rings and rays round it in the "
                        "solid's mid-plane; default its centre)")
    b.add_argument("--density", type=float, metavar="KG_M3",
                   help=f"density in kg/m^3 (default: the --material's, else the source's, else {DEFAULT_DENSITY_SI:g})")
    b.add_argument("--grain-ratio", type=float, default=d.grain_ratio, metavar="R",
                   help="shards R times longer along the grain than across it, as wood splits (default %(default)g: "
                        "no grain)")
    b.add_argument("--grain", type=_triple, metavar="X,Y,Z",
                   help="the grain's direction with --grain-ratio (default: the solid's longest axis)")
    b.add_argument("--material", choices=MATERIAL_NAMES, metavar="NAME",
                   help=f"a material preset ({', '.join(MATERIAL_NAMES)}): its density and strengths from published "
                        "values (docs/design.md) where --density and the strengths are not given")
    b.add_argument("--flatten", action="store_true", help="write one self-contained layer")
    b.add_argument("--glue", action=argparse.BooleanOptionalAction, default=d.glue,
                   help="bond shards that share a face with breakable PhysicsFixedJoints (default: on)")
    _add_level_options(b, d)
    b.add_argument("--strength", type=float, metavar="PA",
                   help=f"tensile strength of the glue in pascals (default {DEFAULT_TENSILE_PA:g}); see README: Glue")
    b.add_argument("--compressive-strength", type=float, metavar="PA",
                   help=f"compressive strength in pascals (default {COMPRESSIVE_RATIO:g}x the tensile)")
    b.add_argument("--shear-strength", type=float, metavar="PA",
                   help=f"shear strength in pascals (default {SHEAR_RATIO:g}x the tensile)")
    b.add_argument("--min-volume", type=float, default=d.min_volume, metavar="FRACTION",
                   help="merge shards smaller than this fraction of the solid into a neighbour "
                        "(default %(default)g: none)")
    b.add_argument("--repair", action="store_true",
                   help="try to close and re-orient a source mesh that is not a closed solid, and say what changed")
    b.add_argument("--resolution", type=int, default=d.resolution,
                   help="segments around curved primitives (default %(default)s); see the chord error in info")
    b.add_argument("--interior-material", metavar="PATH", help="Material prim in the source for cut faces")
    b.add_argument("--delaunay", choices=DELAUNAY_ENGINES, type=str.lower,
                   help=f"Delaunay engine of the cells (default ${DELAUNAY_ENV}, else {d.engine}: TetGen when "
                        "installed; the engines number the cells apart)")
    b.add_argument("--time", type=float, metavar="TIMECODE",
                   help="read an animated source at this time code (default: its default values, or the stage's "
                        "start time code when the source or its transforms are animated)")


def _add_level_options(b, d) -> None:
    """``build``'s fracture-level options (``--levels``, ``--chunks``, ``--level-strength``); d: the
    ``BuildOptions`` defaults."""
    b.add_argument("--levels", type=int, default=d.levels, metavar="L",
                   help="fracture levels: chunks of shards glued more weakly, the fractureLevel variant set "
                        "choosing chunk or shard bodies (default %(default)s: shards only)")
    b.add_argument("--chunks", type=int, metavar="K",
                   help="chunks at level 1 with --levels (default: the shard count to the power 1/L)")
    b.add_argument("--level-strength", type=_pascals, metavar="S1,S2,...",
                   help="tensile strength in pascals of each level's bonds, level 1 first (default: --strength "
                        "for every level); compressive and shear strengths scale alike")


def _add_level_choice(p, what: str) -> None:
    """``--level chunks|shards`` on ``p`` (``simulate``, ``verify``): ``what`` it does."""
    p.add_argument("--level", choices=LEVELS, default=None,
                   help=f"a stage with fracture levels: {what}; PyBullet only: PhysX runs the fractureLevel variant "
                        "the stage selects")


def parser() -> argparse.ArgumentParser:
    """The ``usdfracture`` argument parser, every command and its options (``build_options`` turns
    parsed ``build`` arguments into the library's keyword options)."""
    p = _Parser(prog="usdfracture", description="Pre-fractured physics assets from USD, without a DCC.")
    p.add_argument("--debug", action="store_true", help="show tracebacks")
    p.add_argument("--version", action="version", version=f"usdfracture {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    b = sub.add_parser("build", help="fracture a solid into a USD stage of rigid-body shards")
    b.add_argument("src", help="USD layer (.usda/.usdc/.usdz) or mesh file (.obj/.stl/.ply/.glb/.off)")
    b.add_argument("-o", "--out", help="output layer (.usdc/.usd/.usda/.usdz; default SRC.fractured.usdc)")
    add_build_options(b)
    b.add_argument("--json", action="store_true", help="print the summary as JSON")
    b.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors")
    s = sub.add_parser("simulate", help="simulate a UsdPhysics stage in PyBullet (or PhysX) and bake the motion to USD")
    s.add_argument("stage")
    s.add_argument("-o", "--out", required=True, help="baked layer (.usda/.usdc); it sublayers STAGE")
    s.add_argument("--seconds", type=float, default=3.0)
    s.add_argument("--hz", type=float, default=240.0, help="physics steps per second")
    s.add_argument("--fps", type=float, help=f"time samples per second (default {DEFAULT_FPS:g}, or --hz when that is lower)")
    s.add_argument("--substeps", type=int, default=1)
    s.add_argument("--iterations", type=int, default=None,
                   help="solver iterations per step (default 100; PhysX: its position iterations, default 16, at most 255)")
    s.add_argument("--ground", choices=["auto", "none"], default="auto",
                   help="auto: a plane under the asset when the stage has no static collider")
    s.add_argument("--impact", type=_triple, metavar="X,Y,Z", help="impact point (stage units)")
    s.add_argument("--impact-kind", choices=["projectile", "radial"], default="projectile")
    s.add_argument("--impact-velocity", type=_triple, metavar="VX,VY,VZ", default=None,
                   help="projectile velocity in m/s (default 10 m/s horizontally along -X)")
    s.add_argument("--impact-mass", type=float, default=5.0, help="projectile mass in kg")
    s.add_argument("--impact-radius", type=float, default=0.1, help="projectile radius in m")
    s.add_argument("--impulse", type=float, default=50.0, help="radial impulse at the centre, N s")
    s.add_argument("--glue-model", choices=GLUE_MODELS, default=None, help=GLUE_HELP)
    _add_level_choice(s, "simulate its shards (default; chunks are one body each until their own bonds break) "
                         "or its chunk bodies (what a plain engine sees)")
    s.add_argument("--engine", choices=ENGINES, default="bullet", help=ENGINE_HELP)
    s.add_argument("-q", "--quiet", action="store_true")

    a = sub.add_parser("batch", help="fracture many assets (files, folders, CSV/JSON manifests) into a folder, "
                                     "resumably, on local processes or a Dask cluster")
    a.add_argument("inputs", nargs="+", metavar="INPUT", help="source file, folder of sources, or manifest (.csv/.json)")
    a.add_argument("-o", "--out", required=True, metavar="OUTDIR", help="folder of the outputs and batch-results.csv")
    add_build_options(a)
    a.add_argument("--workers", type=int, metavar="K", help="local worker processes (default: one per core)")
    a.add_argument("--scheduler", metavar="ADDRESS",
                   help="send the builds to this dask.distributed scheduler (pip install 'usdfracture[dask]')")
    a.add_argument("--force", action="store_true", help="rebuild outputs that are up to date")
    a.add_argument("--verify", action="store_true", help="run verify on each output and record it")
    a.add_argument("--json", action="store_true", help="print the results as JSON")
    a.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors")

    v = sub.add_parser("verify", help="round-trip physics and geometry report; exit 1 on failure")
    v.add_argument("stage")
    v.add_argument("--json", action="store_true")
    v.add_argument("--seconds", type=float, default=2.0)
    v.add_argument("--hz", type=float, default=240.0)
    v.add_argument("--glue-model", choices=GLUE_MODELS, default=None, help=GLUE_HELP)
    _add_level_choice(v, "check only this fractureLevel variant (default: both)")
    v.add_argument("--engine", choices=ENGINES, default="bullet", help=ENGINE_HELP)
    v.add_argument("-q", "--quiet", action="store_true", help="no progress line (the report is still printed)")

    w = sub.add_parser("preview", help="an exploded view of fractured stages (side by side) as a PNG")
    w.add_argument("stages", nargs="+", metavar="STAGE")
    w.add_argument("-o", "--out", required=True, help="the picture (.png)")
    w.add_argument("--explode", type=float, default=0.35,
                   help="how far shards move out, times their distance from the centre (default 0.35)")
    w.add_argument("--by", choices=("material", "chunk"), default="material",
                   help="colour by surface and cut faces (default), or by chunk (fracture levels: each chunk "
                        "moved out as one)")

    i = sub.add_parser("info", help="summarise a fractured stage")
    i.add_argument("stage")
    i.add_argument("--json", action="store_true", help="machine-readable output")

    for extra in _extra_commands():
        extra(sub)
    for command in sub.choices.values():  # --debug also after the subcommand
        command.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help="show tracebacks")
    return p


def _extra_commands():
    """Subcommands that live in their own modules (benchmarks)."""
    from .bench.cli import add_bench_command

    return [add_bench_command]


def _cmd_build(args) -> int:
    from .build import build

    with _closing(_progress(not (args.quiet or args.json), "build")) as bar:
        summary = build(args.src, args.n, out=args.out, progress=bar, **build_keywords(args))
    for line in build_notes(summary):
        print(line, file=sys.stderr)
    if args.json:
        print(json.dumps(summary, indent=1))
    elif not args.quiet:
        print(
            f"wrote {summary['out']}: {summary['shards']} shards under {summary['root']}, "
            f"volume {summary['volume']:.6g} (source {summary['source_volume']:.6g}), mass {summary['mass']:.6g}, "
            f"{summary['bonds']} bonds"
        )
    return 0


def build_notes(summary: dict) -> list[str]:
    """The lines a build prints on stderr from its summary: what --repair changed, where --noise was
    lowered, how far sites a hair off a lattice were snapped."""
    notes = [f"repaired {change}" for change in summary["repairs"]]
    detail = summary.get("detail")
    if detail and detail["clamped_faces"]:
        notes.append(f"usdfracture: note: --noise lowered on {detail['clamped_faces']} of {detail['cut_faces']} "
                     "cut faces where it would have made a thin shard cross itself")
    if summary["sites_moved"]:
        notes.append(f"usdfracture: note: the sites were a hair off co-spherical (a jittered lattice?); they were "
                     f"snapped to a grid to be cut, each moving at most {summary['sites_moved']:.3g} stage units")
    return notes


def _cmd_batch(args) -> int:
    from .batch import batch

    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers must be at least 1, got {args.workers}")
    with _closing(_progress(not (args.quiet or args.json), "batch")) as bar:
        report = batch(args.inputs, args.out, args.n, workers=args.workers, scheduler=args.scheduler,
                       force=args.force, verify=args.verify, progress=bar, **build_keywords(args))
    if args.json:
        print(json.dumps(report, indent=1))
    elif not args.quiet:
        for row in report["results"]:
            if row["status"] == "failed":
                print(f"failed {row['asset']}: {row['error']}", file=sys.stderr)
        seconds = sum(float(r["seconds"] or 0) for r in report["results"])
        print(f"{report['built']} built, {report['skipped']} up to date, {report['failed']} failed "
              f"({seconds:.1f} s of builds); results in {report['table']}")
    return 1 if report["failed"] else 0


def build_keywords(args) -> dict:
    """``build``'s keyword options from arguments parsed by ``add_build_options`` (all but n); the
    Delaunay engine from ``--delaunay``, else ``$USDFRACTURE_DELAUNAY``, else ``auto``."""
    return dict(engine=_delaunay_engine(args.delaunay), seed=args.seed, prim=args.prim, method=args.method, impact=args.impact, density=args.density,
                flatten=args.flatten, resolution=args.resolution, interior_material=args.interior_material,
                repair=args.repair, glue=args.glue, strength=args.strength,
                compressive_strength=args.compressive_strength, shear_strength=args.shear_strength,
                min_volume=args.min_volume, time=args.time, variants=args.variants, noise=args.noise,
                noise_frequency=args.noise_frequency, noise_octaves=args.noise_octaves,
                noise_roughness=args.noise_roughness, noise_resolution=args.noise_resolution,
                levels=args.levels, chunks=args.chunks, level_strength=args.level_strength, material=args.material,
                grain=args.grain, grain_ratio=args.grain_ratio)


def _pascals(text: str) -> tuple:
    """``--level-strength 2e5,1e6`` as a tuple of floats."""
    try:
        return tuple(float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers of pascals, got {text!r}") from None


#: the environment variable that picks the Delaunay engine where ``--delaunay`` is not given
DELAUNAY_ENV = "USDFRACTURE_DELAUNAY"


def _delaunay_engine(given: str | None) -> str:
    """``--delaunay``, else ``$USDFRACTURE_DELAUNAY`` (checked), else ``auto``."""
    from .geometry.delaunay import ENGINES as DELAUNAY_ENGINES

    if given is not None:
        return given
    value = os.environ.get(DELAUNAY_ENV, "").strip().lower()
    if value and value not in DELAUNAY_ENGINES:
        raise InputError(f"{DELAUNAY_ENV}={value!r} is not one of {', '.join(DELAUNAY_ENGINES)}")
    return value or "auto"


def _cmd_simulate(args) -> int:
    from .bullet.simulate import Settings, bake
    from .bullet.loader import open_stage
    from pxr import UsdGeom

    projectile = radial = None
    if args.impact is not None:
        mpu = float(UsdGeom.GetStageMetersPerUnit(open_stage(args.stage)))
        point = [c * mpu for c in args.impact]
        if args.impact_kind == "projectile":
            velocity = args.impact_velocity or [-10.0, 0.0, 0.0]
            projectile = dict(target=point, velocity=velocity, mass=args.impact_mass, radius=args.impact_radius)
        else:
            radial = dict(centre=point, impulse=args.impulse, radius=1.0)
    physx = args.engine == "physx"
    if physx and args.level is not None:
        raise InputError("--level is PyBullet's; PhysX simulates the stage's fractureLevel variant as selected")
    iterations = args.iterations if args.iterations is not None else 16 if physx else 100
    settings = Settings(hz=args.hz, substeps=args.substeps, iterations=iterations, ground=args.ground)
    if physx and args.glue_model is not None:
        raise InputError("--glue-model is PyBullet's; PhysX simulates the stage's own joints (drop --glue-model)")
    with _closing(_progress(not args.quiet, "simulate")) as bar:
        if physx:
            from .physx.simulate import bake as bake_physx

            summary = bake_physx(args.stage, args.out, seconds=args.seconds, fps=args.fps, settings=settings,
                                 projectile=projectile, radial=radial, progress=bar)
        else:
            summary = bake(args.stage, args.out, seconds=args.seconds, fps=args.fps, settings=settings,
                           projectile=projectile, radial=radial, progress=bar, glue_model=args.glue_model or "cluster",
                           level=args.level)
    if not args.quiet:
        broken = (f"; PhysX: {summary['bonds_broken']} bonds broken, {summary['pieces']} pieces"
                  if "bonds_broken" in summary else "")
        print(f"wrote {summary['out']}: {summary['bodies']} bodies, {summary['frames']} frames over {args.seconds:g} s"
              f"{broken}")
    return 0


def _cmd_verify(args) -> int:
    from .bullet.verify import format_report, verify

    if args.engine == "physx" and args.glue_model is not None:
        raise InputError("--glue-model is PyBullet's; PhysX simulates the stage's own joints (drop --glue-model)")
    if args.engine == "physx" and args.level is not None:
        raise InputError("--level is PyBullet's; PhysX checks the stage's fractureLevel variant as selected")
    with _closing(_progress(not (args.quiet or args.json), "verify")) as bar:
        if args.engine == "physx":
            from .physx.verify import verify as verify_physx

            report = verify_physx(args.stage, seconds=args.seconds, hz=args.hz)
        else:
            report = verify(args.stage, seconds=args.seconds, hz=args.hz, glue_model=args.glue_model or "cluster",
                            progress=bar, level=args.level)
    print(json.dumps(report, indent=1) if args.json else format_report(report))
    return 0 if report["ok"] else 1


def _cmd_preview(args) -> int:
    from .usd.preview import preview

    print(f"wrote {preview(args.stages, args.out, explode=args.explode, by=args.by)}")
    return 0


def _cmd_info(args) -> int:
    from .usd.info import stage_info

    report = stage_info(args.stage)
    if args.json:
        print(json.dumps(report, indent=1))
    else:
        for key, value in report.items():
            print(f"{key}: {value}")
    return 0


#: optional packages and what to install for them (the one line a missing one gets)
OPTIONAL = {"pybullet": "pip install 'usdfracture[bullet]' (PyBullet has wheels for CPython 3.8-3.11)",
            "matplotlib": "pip install 'usdfracture[preview]' (pictures) or 'usdfracture[bench]'", "pyvoro": "pip install 'usdfracture[bench]'",
            "dask": "pip install 'usdfracture[dask]'", "distributed": "pip install 'usdfracture[dask]'",
            "ovphysx": "pip install 'usdfracture[physx]' (NVIDIA PhysX: ovphysx and ovstage)",
            "ovstage": "pip install 'usdfracture[physx]' (NVIDIA PhysX: ovphysx and ovstage)",
            "warp": "pip install 'usdfracture[physx]' (ovphysx needs warp-lang)",
            "physx_usd_schemas": "pip install 'usdfracture[physx]' (ovphysx reads the PhysX schemas from "
                                 "physx-usd-schemas)"}


class Terminated(BaseException):
    """SIGTERM, raised where the process is, so every ``finally`` (temporary files) runs."""


def _terminate(signum, frame):
    raise Terminated()


def _quiet_warnings(debug: bool):
    """stderr is for errors: numpy's RuntimeWarnings (handled edge cases) are dropped, and every
    other Python warning (the loader's notes on what it cannot model) is one line."""
    import warnings

    def show(message, category, filename, lineno, file=None, line=None):
        print(f"usdfracture: note: {message}", file=sys.stderr)

    if not debug:
        warnings.simplefilter("ignore", RuntimeWarning)
        warnings.showwarning = show


def main(argv=None) -> int:
    import signal

    argv = sys.argv[1:] if argv is None else argv
    debug = "--debug" in argv
    from pxr import UsdUtils

    previous = signal.signal(signal.SIGTERM, _terminate)
    _quiet_warnings(debug)
    usd_messages = UsdUtils.CoalescingDiagnosticDelegate()  # OpenUSD's own warnings: kept off stderr
    try:
        args = parser().parse_args(argv)
        handler = {"build": _cmd_build, "batch": _cmd_batch, "info": _cmd_info, "preview": _cmd_preview,
                   "simulate": _cmd_simulate,
                   "verify": _cmd_verify}.get(args.command) or args.handler
        return handler(args)
    except UsdFractureError as e:
        if debug:
            raise
        print(f"usdfracture: error: {e}", file=sys.stderr)
        return e.exit_code
    except ModuleNotFoundError as e:
        if debug or e.name not in OPTIONAL:
            raise
        print(f"usdfracture: error: this command needs {e.name}, which is not installed: {OPTIONAL[e.name]}",
              file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("usdfracture: interrupted", file=sys.stderr)
        return 130
    except Terminated:
        print("usdfracture: terminated", file=sys.stderr)
        return 143
    finally:
        signal.signal(signal.SIGTERM, previous)
        if debug:
            for d in usd_messages.TakeUncoalescedDiagnostics():
                print(f"usdfracture: USD: {d.commentary}", file=sys.stderr)


def entry() -> None:
    """The ``usdfracture`` command: ``main``, then exit without Python's teardown. Once a
    command has returned, everything it wrote is saved and closed; what is left is freeing
    OpenUSD's, NumPy's and SciPy's objects, a noticeable share of a short command (figures:
    docs/benchmarks.md). An exception that escapes ``main`` still exits the usual way, with its traceback."""
    import os

    code = main()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except OSError:  # a reader that stopped reading (`| head`): nothing more to tell it
            pass
    os._exit(code if isinstance(code, int) else 0)


if __name__ == "__main__":
    entry()
