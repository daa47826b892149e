"""``build``: source file in, fractured USD stage out (the library behind ``usdfracture build``)."""
from __future__ import annotations

import os
from typing import Any, Callable

from .usd.author import Pattern, check_output_path, default_output_path, plan_stage, write_plan
from .mechanics.bonds import find_bonds
from .geometry.detail import roughen
from .errors import InputError
from .fracture import fracture
from .geometry.givensites import check_given_sites
from .mechanics.levels import chunk_bonds, chunk_levels, default_chunks
from .mechanics.merge import merge_small
from .options import BuildOptions, build_options
from .usd.source import load_source


def build(src: str, n: int | None = 50, *, out: str | None = None,
          progress: Callable[..., None] | None = None, **options: Any) -> dict:
    """Fracture the solid in ``src`` into ``n`` shards and write the stage to ``out``.

    src: a USD layer or a mesh file; out: default ``<src stem>.fractured.usdc`` next to the source.
    options (``options.BuildOptions``, all checked before any work starts):
    seed; prim: the solid prim (default: the only one); sites (k, 3) (replace n) / method / impact:
    in the frame of the source prim's parent (world units of the stage); density: kg/m^3 (default
    the material's, else the source's MassAPI or physics material density, else 1000); material: a
    preset (``mechanics.presets.MATERIALS``: concrete, glass, wood, stone, brick, ceramic, ice) whose
    density and strengths stand where none are given; grain (3,), grain_ratio: cells that many times
    longer along the grain (a direction in the parent's frame; default the solid's longest axis); flatten; resolution (segments
    around curved primitives); interior_material: a Material prim for the cut faces; repair: try to
    close and re-orient a source Mesh that is not a closed solid; glue: bond every pair of shards
    that share a cut face (``PhysicsFixedJoint`` per bond) so the asset stands as one object until
    something breaks it; strength, compressive_strength, shear_strength: the glue's tensile,
    compressive and shear strengths in Pa (``bonds.Strength``); min_volume: merge shards below this
    fraction of the solid's volume into a neighbour; variants: K fracture patterns (seeds seed ..
    seed + K - 1) in one stage, switched by the fracture root's ``pattern`` variant set; noise:
    rough cut faces (``detail``: amplitude as a fraction of the shard size; noise_frequency,
    noise_octaves, noise_roughness, noise_resolution), the planar cells kept as the colliders and
    for the bonds (their areas and centroids are the planar faces'); engine: the Delaunay engine
    (``auto``: TetGen when installed, ``qhull``, ``tetgen``).
    progress(done, total, what): the step running (cutting cells, finding bonds, writing shards,
    saving; total 0 when it cannot tell how far it is) and how far it is.
    Returns a summary: output path, shard count, total volume and mass (stage units), bonds,
    ``delaunay`` (the engine the cells came from: ``qhull`` where TetGen's tetrahedra failed), ``sites_moved`` (how far, in stage units, the
    farthest site was snapped to cut sites a hair off a lattice; 0 as a rule), and ``repairs``, what ``repair`` changed
    (with variants, ``patterns``: name, shards, bonds of each;
    with noise, ``detail``: triangles, cut faces, and how many had their amplitude lowered).
    """
    opts = build_options(n, **options)
    out = out or default_output_path(src)
    check_output_path(src, out)
    source = load_source(src, opts.prim, resolution=opts.resolution, repair=opts.repair, time=opts.time)
    inputs = recorded_inputs(opts, src)
    # sites and the impact point are given in the parent's frame; the solid is in the root frame
    impact = None if opts.impact is None else source.frame.from_parent(opts.impact)[0]
    if impact is not None and not source.solid.contains(impact[None], tol=1e-9 * source.solid.scale)[0]:
        raise InputError(f"--impact {list(opts.impact)}: the point is not inside or on the solid")
    sites = None if opts.sites is None else source.frame.from_parent(opts.sites)
    if sites is not None:
        check_given_sites(source.solid, sites, opts.sites, source.parent_path)
    patterns = []
    say = progress or (lambda done, total, what=None: None)
    for k, seed in enumerate(range(opts.seed, opts.seed + opts.variants)):
        say(k, opts.variants, "cutting cells")
        fr = fracture(source.solid, opts.n, seed=seed, sites=sites, method=opts.method, impact=impact,
                      engine=inputs["delaunay"], grain=opts.grain, grain_ratio=opts.grain_ratio)
        fr = merge_small(fr, opts.min_volume)
        if opts.glue:
            say(k, opts.variants, "finding bonds")
        bonds = find_bonds(fr) if opts.glue else None  # of the planar faces (the colliders)
        levels = _levels(fr, bonds, opts, seed) if opts.levels > 1 else {}
        if opts.noise:
            fr = roughen(fr, opts.detail(), seed)
        name = variant_name(seed) if opts.variants > 1 else None
        patterns.append(Pattern(fr, bonds, opts.strengths() if opts.glue else None, name, **levels))
    used = _engine_used(patterns)
    record = _record(inputs, patterns[0], used)
    plan = plan_stage(source, patterns, out, density_si=opts.density_si(), flatten=opts.flatten,
                      interior_material=opts.interior_material, record=record)
    summary = write_plan(plan, progress=None if progress is None else _writing(progress))
    summary["source_volume"] = float(source.solid.volume)
    summary["chord_error"] = float(source.chord_error)
    summary["repairs"] = list(source.repairs)
    summary["bonds"] = _bond_count(patterns[0])
    summary["delaunay"] = used
    summary["sites_moved"] = max(p.fracture.sites_moved for p in patterns)  # snapped to be cut (stage units)
    if opts.noise:
        detailed = patterns[0].fracture
        summary["detail"] = dict(triangles=detailed.triangle_count, cut_faces=detailed.regions,
                                 clamped_faces=detailed.clamped)
    if len(patterns) > 1:
        summary["patterns"] = [dict(name=p.name, shards=len(p.fracture), bonds=_bond_count(p)) for p in patterns]
    return summary


def _levels(fr, bonds, opts: BuildOptions, seed: int) -> dict:
    """A levels pattern's ``Pattern`` fields: its chunk tree (``levels.chunk_levels``, clustering
    the planar shards ``fr`` along their ``bonds``), the level-1 chunks' bonds and each level's
    strength."""
    chunks = opts.chunks or default_chunks(len(fr), opts.levels)
    if chunks >= len(fr):
        fewer = " or fewer --chunks" if opts.chunks is not None and opts.chunks > 2 else ""
        raise InputError(f"--levels {opts.levels}: {len(fr)} shards are too few for {chunks} chunks "
                         f"(each chunk needs at least two); give more shards{fewer}")
    tree = chunk_levels(fr.centers_of_mass, bonds.pairs, opts.levels, chunks, seed)
    return dict(levels=tree, chunk_bonds=chunk_bonds(fr, bonds, tree), level_strengths=opts.level_strengths())


def _record(inputs: dict, first: Pattern, used: str) -> dict:
    """What the output records (``recorded_inputs``) and what came of it: shards and bonds of the
    first pattern, the grain cut along (the solid's longest axis when none was given) and the
    Delaunay engine where TetGen's tetrahedra failed and Qhull's were cut."""
    result = dict(shards=len(first.fracture), bonds=_bond_count(first))
    if first.fracture.grain is not None:
        result["grain"] = [round(float(v), 12) for v in first.fracture.grain]
    if used != inputs["delaunay"]:
        result["delaunay"] = used
    return {**inputs, "result": result}


def _writing(progress: Callable[..., None]) -> Callable[..., None]:
    """``progress`` with "writing shards" as the step where the writer names none."""
    def writing(done, total, what="writing shards"):
        progress(done, total, what)

    return writing


def variant_name(seed: int) -> str:
    """The ``pattern`` variant of the fracture made with ``seed``."""
    return f"seed{seed}"


def recorded_inputs(opts: BuildOptions, src: str) -> dict:
    """What an output records of its inputs, by which ``batch`` tells a current output: the
    options, the source's content and that of every layer and asset its composition reads, and the
    Delaunay engine it resolves to (the engines number the cells apart)."""
    return {**opts.record(), "source_sha256": file_digest(src), "dependencies_sha256": dependencies_digest(src),
            "delaunay": opts.delaunay_engine()}


def _engine_used(patterns: list) -> str:
    """The Delaunay engine the patterns' cells came from (``qhull``, ``tetgen``, or ``qhull+tetgen``
    where the fallback struck some patterns and not others)."""
    return "+".join(sorted({p.fracture.delaunay for p in patterns}))


def file_digest(path: str) -> str:
    """``sha256:<hex>`` of a file's bytes (recorded in the output, so ``batch`` can tell a changed
    source from an unchanged one by content, not by time)."""
    import hashlib

    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            digest.update(chunk)
    return "sha256:" + digest.hexdigest()


def dependencies_digest(src: str) -> str:
    """``sha256:<hex>`` of every file a USD source's composition reads besides itself (sublayers,
    references, payloads, in every variant; and assets), by its path relative to the source's folder
    and its content; a path that does not resolve counts by its name, so its appearing changes the
    digest too. Layers inside a ``.usdz`` are in the package's own digest. Mesh files: no others."""
    import hashlib

    from .usd.source import USD_EXTENSIONS

    digest = hashlib.sha256()
    if src.lower().endswith(USD_EXTENSIONS):
        from pxr import UsdUtils

        layers, assets, unresolved = UsdUtils.ComputeAllDependencies(src)
        base = os.path.dirname(os.path.abspath(src))
        files = {os.path.realpath(p) for p in [*(layer.realPath for layer in layers), *assets]
                 if p and "[" not in p and os.path.isfile(p)} - {os.path.realpath(src)}
        for path in sorted(files):
            digest.update(f"{os.path.relpath(path, base)}\0{file_digest(path)}\n".encode())
        for path in sorted(unresolved):
            digest.update(f"missing {path}\n".encode())
    return "sha256:" + digest.hexdigest()


def _bond_count(pattern: Pattern) -> int:
    return len(pattern.bonds) if pattern.bonds is not None else 0
