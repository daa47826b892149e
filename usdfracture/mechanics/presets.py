"""Material presets (``--material``): a density and the glue's three strengths from published values,
so a user sets a material rather than numbers. Each value's source is in ``Preset.source``
(docs/design.md has the table). Strengths are characteristic or typical values of the named
standard or survey; real pieces vary by tens of percent round them.
"""
from __future__ import annotations

from dataclasses import dataclass

from ..errors import InputError


@dataclass(frozen=True)
class Preset:
    """A material: density kg/m^3; tensile, compressive and shear strengths Pa; where they are from."""

    density: float
    tensile: float
    compressive: float
    shear: float
    source: str


MATERIALS = {
    "concrete": Preset(2400.0, 2.9e6, 30e6, 2.9e6,
                       "C30/37, EN 1992-1-1:2004 Table 3.1: f_ck 30 MPa, f_ctm 2.9 MPa; shear taken as f_ctm "
                       "(maximum principal stress); density of normal-weight concrete, EN 1991-1-1 Table A.1"),
    "glass": Preset(2500.0, 45e6, 1000e6, 45e6,
                    "annealed soda-lime float glass, EN 572-1:2012: density 2500 kg/m^3, characteristic bending "
                    "strength 45 MPa; compressive strength the commonly quoted order of 1 GPa (glass breaks in "
                    "tension long before)"),
    "wood": Preset(420.0, 14.5e6, 21e6, 4.0e6,
                   "softwood C24, EN 338:2016 Table 1, along the grain: f_t,0,k 14.5 MPa, f_c,0,k 21 MPa, "
                   "f_v,k 4.0 MPa, mean density 420 kg/m^3 (across the grain f_t,90,k is 0.4 MPa, not modelled)"),
    "stone": Preset(2650.0, 10e6, 150e6, 10e6,
                    "granite, Goodman, Introduction to Rock Mechanics (2nd ed., 1989), ch. 3: uniaxial compressive "
                    "100-250 MPa, tensile 7-25 MPa; density 2650 kg/m^3"),
    "brick": Preset(1900.0, 2.0e6, 20e6, 2.0e6,
                    "fired clay brick: compressive 20 MPa, a common declared strength of EN 771-1:2011 units "
                    "(declared by class, 10-100 MPa), tensile a tenth of it (the brittle ratio the glue's "
                    "defaults use); gross density 1900 kg/m^3"),
    "ceramic": Preset(2400.0, 50e6, 500e6, 50e6,
                      "siliceous porcelain C 110, IEC 60672-3:1997: bending strength 50 MPa unglazed, density "
                      "from 2200 kg/m^3; compressive taken as 10x the tensile (the brittle ratio)"),
    "ice": Preset(917.0, 1.0e6, 10e6, 1.0e6,
                  "freshwater ice at -10 C, Petrovic, J. Mater. Sci. 38 (2003) 1-6: tensile 0.7-3.1 MPa, compressive "
                  "5-25 MPa; density 917 kg/m^3"),
}


def preset(name: str) -> Preset:
    """The ``Preset`` called ``name`` (``--material``), or ``InputError`` naming the choices."""
    if name not in MATERIALS:
        raise InputError(f"--material must be one of {', '.join(MATERIALS)}, got {name!r}")
    return MATERIALS[name]
