"""Glue mechanics: simulated against closed-form critical strengths (both glue models), drop tests at
concrete's strengths, and what the loops around PyBullet cost (``mechanics.csv``, ``mechanics.png``).

A structure is built with a strength ten times its closed-form critical one and simulated; the
largest load over capacity its bonds reach, times ten, is the strength at which the simulation
would first break it: the simulated critical strength (1.0 x the closed form when exact)."""
from __future__ import annotations

import os
import statistics
import tempfile
import time

CONCRETE = dict(strength=2.9e6, compressive_strength=30e6, shear_strength=2.9e6)  #: C30/37, EN 1992-1-1
OVERSTRENGTH = 10.0


def run_mechanics_bench(out_dir: str, *, quick: bool = False, repeat: int = 3, echo=print) -> list[dict]:
    from .report import write_csv

    rows = _critical_strengths(echo, quick)
    rows += _drops(echo, quick)
    rows += _loop_costs(echo, quick, repeat)
    write_csv(os.path.join(out_dir, "mechanics.csv"), rows)
    _chart([r for r in rows if r["case_kind"] == "critical strength"], os.path.join(out_dir, "mechanics.png"))
    return rows


def _critical_strengths(echo, quick) -> list[dict]:
    from .structures import bar, cases, hold, simulate

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, geometry, held, setup, critical, _, which in cases():
            if quick and name.endswith("20"):
                continue
            path = bar(tmp, name.replace(" ", "_"), **geometry, **{which: OVERSTRENGTH * critical,
                                                                    **({"strength": 1e9} if which != "strength" else {})})
            if held:
                hold(path, *held)
            for model, iterations in (("cluster", 50), ("joints", 50), ("joints", 200)):
                if model == "joints" and name.startswith("column"):
                    continue  # the joint model's column: its soft constraints let it sink, not crush
                _, peak = simulate(path, model, setup=setup, iterations=iterations)
                rows.append(dict(case_kind="critical strength", case=name, model=model, iterations=iterations,
                                 closed_form_pa=critical, simulated_pa=OVERSTRENGTH * critical * peak,
                                 simulated_over_closed_form=OVERSTRENGTH * peak))
                echo(f"{name:26s} {model:7s} {iterations:3d} it: simulated / closed-form critical "
                     f"{OVERSTRENGTH * peak:.3f}")
    return rows


def _drops(echo, quick) -> list[dict]:
    """Cubes of 50 shards at concrete's strengths dropped on rigid ground: pieces and bonds broken."""
    import warnings

    from ..build import build
    from ..bullet import load
    from ..bullet.materials import Material
    from ..bullet.simulate import Settings, add_ground, configure, lowest_point, run, set_friction
    from .report import concrete_cube

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for size in (0.2, 1.0):
            path = os.path.join(tmp, f"cube{size}.usdc")
            src = concrete_cube(tmp, size, name=f"cube{size}.usda")
            for label, strengths in (("concrete", CONCRETE), ("default", {})):
                build(src, 50, out=path, seed=0, **strengths)
                for height in ((1.0,) if quick else (0.2, 1.0)):
                    for model in ("cluster", "joints"):
                        with warnings.catch_warnings():
                            warnings.simplefilter("ignore")
                            scene = load(path, glue_model=model)
                        with scene:
                            settings = Settings(iterations=50)
                            configure(scene, settings)
                            add_ground(scene, lowest_point(scene) - height, material=Material(0.6, 0.6, 0.0))
                            set_friction(scene, 0.6)
                            run(scene, (2 * height / 9.81) ** 0.5 + 0.5, settings)
                            rows.append(dict(case_kind="drop", case=f"{size} m cube, {label}, dropped {height} m",
                                             model=model, pieces=len(scene.glue.pieces()),
                                             bonds_broken=len(scene.glue.broken_log), bonds=len(scene.glue.joints)))
                        echo(f"{size} m cube ({label} strengths) dropped {height} m, {model:7s}: "
                             f"{rows[-1]['pieces']} pieces, {rows[-1]['bonds_broken']} of {rows[-1]['bonds']} bonds broke")
    return rows


def _loop_costs(echo, quick, repeat) -> list[dict]:
    """Seconds of ``simulate`` (200 shards, 1 s at 240 Hz) inside PyBullet's stepSimulation and
    outside it (loading, our glue model, recording, the bake), and ``verify`` wall times."""
    from ..build import build
    from ..bullet import quiet
    from ..bullet.simulate import Settings, bake
    from ..bullet.verify import verify
    from .report import concrete_cube

    pb = quiet.pybullet()
    original = pb.stepSimulation
    spent = [0.0]

    def timed(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return original(*args, **kwargs)
        finally:
            spent[0] += time.perf_counter() - t0

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        src = concrete_cube(tmp)
        for glue in (True, False):
            path = os.path.join(tmp, f"c200{glue}.usdc")
            build(src, 200, out=path, seed=1, glue=glue)
            for model in (("cluster", "joints") if glue else ("none",)):
                totals, inside = [], []
                for _ in range(1 if quick else repeat):
                    spent[0] = 0.0
                    pb.stepSimulation = timed
                    try:
                        t0 = time.perf_counter()
                        bake(path, os.path.join(tmp, "baked.usda"), seconds=1.0, settings=Settings(), glue_model=model)
                        totals.append(time.perf_counter() - t0)
                        inside.append(spent[0])
                    finally:
                        pb.stepSimulation = original
                total, step = statistics.median(totals), statistics.median(inside)
                rows.append(dict(case_kind="simulate loop", case=f"simulate 200 shards 1 s ({'glued' if glue else 'loose'})",
                                 model=model, seconds=total, in_pybullet_step_s=step, outside_s=total - step))
                echo(f"simulate 200 shards, {model:7s}: {total:.2f} s, {step:.2f} s in PyBullet's step, "
                     f"{total - step:.2f} s outside it")
        for n in ((200,) if quick else (200, 1000)):
            path = os.path.join(tmp, f"v{n}.usdc")
            build(src, n, out=path, seed=1)
            t0 = time.perf_counter()
            report = verify(path)
            rows.append(dict(case_kind="verify", case=f"verify {n} glued shards", model="cluster",
                             seconds=time.perf_counter() - t0, passes=report["ok"]))
            echo(f"verify {n} glued shards: {rows[-1]['seconds']:.1f} s ({'PASS' if report['ok'] else 'FAIL'})")
    return rows


def _chart(rows, path):
    from .report import figure, save

    fig, ax = figure(6.4)
    names = sorted({r["case"] for r in rows}, key=lambda c: [r["case"] for r in rows].index(c))
    for k, (model, iterations, marker) in enumerate((("cluster", 50, "o"), ("joints", 50, "s"), ("joints", 200, "^"))):
        sel = [r for r in rows if r["model"] == model and r["iterations"] == iterations]
        ax.plot([names.index(r["case"]) + 0.15 * (k - 1) for r in sel], [r["simulated_over_closed_form"] for r in sel],
                marker, label=f"{model}, {iterations} iterations", ls="none")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.axhspan(0.8, 1.2, color="0.9", label="within 20 %")
    ax.set_xticks(range(len(names)))
    ax.set_xticklabels(names, rotation=25, ha="right", fontsize=7)
    ax.set_ylabel("simulated / closed-form critical strength")
    ax.set_title("Where glue breaks: simulation against statics")
    save(fig, ax, path)
