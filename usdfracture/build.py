"""``build``: source file in, fractured USD stage out (the library behind ``usdfracture build``)."""
from __future__ import annotations

import numpy as np

from .author import check_output_path, default_output_path, write_stage
from .bonds import Strength, find_bonds
from .errors import InputError
from .fracture import fracture
from .merge import merge_small
from .source import load_source


def build(src: str, n: int = 50, *, out: str | None = None, seed: int = 0, prim: str | None = None,
          sites=None, method: str = "uniform", impact=None, density: float | None = None,
          flatten: bool = False, resolution: int = 48, interior_material: str | None = None,
          repair: bool = False, glue: bool = True, strength: float | None = None,
          compressive_strength: float | None = None, shear_strength: float | None = None,
          min_volume: float = 0.0, progress=None) -> dict:
    """Fracture the solid in ``src`` into ``n`` shards and write the stage to ``out``.

    src: a USD layer or a mesh file; prim: the solid prim (default: the only one).
    sites / impact: in the frame of the source prim's parent (world units of the stage).
    density: kg/m^3; default the source's MassAPI or physics material density, else 1000.
    out: default ``<src stem>.fractured.usda`` next to the source.
    repair: try to close and re-orient a source Mesh that is not a closed solid.
    glue: bond every pair of shards that share a cut face (``PhysicsFixedJoint`` per bond) so the
    asset stands as one object until something breaks it; strength, compressive_strength,
    shear_strength: the material's tensile, compressive and shear strengths in Pa (defaults:
    ``bonds.Strength``).
    min_volume: merge shards below this fraction of the solid's volume into a neighbour.
    Returns a summary: output path, shard count, total volume and mass (stage units), and
    ``repairs``, what ``repair`` changed.
    """
    out = out or default_output_path(src)
    check_output_path(src, out)
    given = {"--strength": strength, "--compressive-strength": compressive_strength,
             "--shear-strength": shear_strength}
    if not glue and any(v is not None for v in given.values()):
        names = ", ".join(k for k, v in given.items() if v is not None)
        raise InputError(f"{names} only applies with glue; drop --no-glue or {names}")
    strengths = Strength.from_options(strength, compressive_strength, shear_strength) if glue else None
    source = load_source(src, prim, resolution=resolution, repair=repair)
    if impact is not None:
        impact = np.asarray(impact, dtype=np.float64).reshape(3)
        if not source.solid.contains(impact[None], tol=1e-9 * source.solid.scale)[0]:
            raise InputError(f"--impact {impact.tolist()}: the point is not inside or on the solid")
    fr = fracture(source.solid, None if sites is not None else n, seed=seed, sites=sites, method=method,
                  impact=impact)
    fr = merge_small(fr, min_volume)
    bonds = find_bonds(fr) if glue else None
    summary = write_stage(source, fr, out, density_si=density, flatten=flatten, interior_material=interior_material,
                          bonds=bonds, strength=strengths, progress=progress)
    summary["source_volume"] = float(source.solid.volume)
    summary["chord_error"] = float(source.chord_error)
    summary["repairs"] = list(source.repairs)
    summary["bonds"] = len(bonds) if bonds is not None else 0
    return summary
