"""The options of a build, checked before any work starts (one place for ``build``, the command
line and ``batch``), with the resource limits that keep a typo from asking for the machine."""
from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, fields

import numpy as np

from .errors import InputError

MAX_SHARDS = 1_000_000  #: most shards one build makes (docs/benchmarks.md has what that costs)
MAX_RESOLUTION = 1024  #: most segments around a curved primitive (a sphere: half a million triangles)
MAX_SEED = 2**31 - 1  #: the seed is stored as a USD int
DEFAULT_DENSITY_SI = 1000.0  #: kg/m^3 when neither --density nor the source gives one: UsdPhysics' own default
DENSITY_RANGE = (1e-3, 1e6)  #: kg/m^3: from a light foam to far past osmium
SITE_METHODS = ("uniform", "clustered", "impact", "glass")
MAX_VARIANTS = 100  #: most fracture patterns (seeds) one stage holds


def _number(name: str, value, low: float, high: float, *, integer: bool = False, inclusive_low: bool = True,
            inclusive_high: bool = True):
    """``value`` as an int or float when it is one and lies in [low, high] (ends open when not
    inclusive), else ``InputError`` naming the option and the bound it passed."""
    ok_type = isinstance(value, (int, np.integer)) if integer else isinstance(value, (int, float, np.number))
    if isinstance(value, bool) or not ok_type:
        raise InputError(f"{name} must be {'an integer' if integer else 'a number'}, got {value!r}")
    if not math.isfinite(float(value)):
        raise InputError(f"{name} must be a finite number, got {value!r}")
    if not (value >= low if inclusive_low else value > low):
        raise InputError(f"{name} must be {'at least' if inclusive_low else 'more than'} {_shown(low)}, got {value!r}")
    if not (value <= high if inclusive_high else value < high):
        raise InputError(f"{name} must be {'at most' if inclusive_high else 'less than'} {_shown(high)}, got {value!r}")
    return int(value) if integer else float(value)


def _shown(bound: float) -> str:
    """A bound as a user reads it: integers in full (2147483647, not 2.14748e+09), else ``%g``."""
    return str(int(bound)) if float(bound).is_integer() and abs(bound) < 1e15 else f"{bound:g}"


@dataclass(frozen=True)
class BuildOptions:
    """Everything a build takes besides the source and the output path (see ``build.build``).
    ``check`` refuses what cannot be done, with the option's command-line name."""

    n: int | None = 50
    seed: int = 0
    prim: str | None = None
    sites: tuple | None = None  # (k, 3) points, as a tuple of tuples (hashable, recordable)
    method: str = "uniform"
    impact: tuple | None = None
    density: float | None = None
    flatten: bool = False
    resolution: int = 48
    interior_material: str | None = None
    repair: bool = False
    glue: bool = True
    strength: float | None = None
    compressive_strength: float | None = None
    shear_strength: float | None = None
    min_volume: float = 0.0
    time: float | None = None
    variants: int = 1  # fracture patterns, seeds seed .. seed + variants - 1, as a variant set
    noise: float = 0.0  # cut-face detail amplitude (fraction of the shard size; 0: planar cuts)
    noise_frequency: float = 1.5
    noise_octaves: int = 3
    noise_roughness: float = 0.5
    noise_resolution: float = 0.15
    engine: str = "auto"  # the Delaunay engine (``delaunay.ENGINES``); recorded as the one it resolves to
    levels: int = 1  # fracture levels (1: shards only); level 1 has about ``chunks`` chunks
    chunks: int | None = None  # level 1's chunk count (None: ``levels.default_chunks``)
    level_strength: tuple | None = None  # tensile strength of each level's bonds (Pa), level 1 first
    material: str | None = None  # a preset (``mechanics.presets``): density and strengths unless given
    grain: tuple | None = None  # the grain's direction (default the solid's longest axis), with grain_ratio
    grain_ratio: float = 1.0  # cells this many times longer along the grain than across it (1: none)

    def check(self) -> "BuildOptions":
        if self.sites is not None:
            sites = np.asarray(self.sites, dtype=np.float64)
            if sites.ndim != 2 or sites.shape[1] != 3 or not len(sites) or not np.all(np.isfinite(sites)):
                raise InputError("sites must be an (n, 3) array of finite numbers, n >= 1")
            if len(sites) > MAX_SHARDS:
                raise InputError(f"{len(sites)} sites: at most {MAX_SHARDS} shards per build")
            if self.n is not None and self.n != len(sites):
                raise InputError(f"n={self.n} but {len(sites)} sites were given; give one or the other")
        else:
            _number("-n", self.n, 1, MAX_SHARDS, integer=True)
        _number("--seed", self.seed, 0, MAX_SEED, integer=True)
        _number("--variants", self.variants, 1, MAX_VARIANTS, integer=True)
        if self.variants > 1 and self.sites is not None:
            raise InputError("--variants needs seeded sites: given sites make one pattern")
        if self.seed + self.variants - 1 > MAX_SEED:
            raise InputError(f"--seed {self.seed} with --variants {self.variants} passes the largest seed {MAX_SEED}")
        if self.method not in SITE_METHODS:
            raise InputError(f"--method must be one of {', '.join(SITE_METHODS)}, got {self.method!r}")
        if self.impact is not None:
            if self.method not in ("impact", "glass"):
                raise InputError("--impact needs --method impact or glass")
            if len(self.impact) != 3 or not all(math.isfinite(float(v)) for v in self.impact):
                raise InputError(f"--impact must be three finite numbers X,Y,Z, got {self.impact!r}")
        if self.density is not None:
            _number("--density", self.density, *DENSITY_RANGE)
        if self.material is not None:
            from .mechanics.presets import preset

            preset(self.material)
        _number("--grain-ratio", self.grain_ratio, 0.01, 100.0)
        if self.grain is not None:
            if self.grain_ratio == 1.0:
                raise InputError("--grain only applies with --grain-ratio other than 1")
            if len(self.grain) != 3 or not all(math.isfinite(float(v)) for v in self.grain) or not any(self.grain):
                raise InputError(f"--grain must be three finite numbers X,Y,Z, not all 0, got {self.grain!r}")
        _number("--resolution", self.resolution, 8, MAX_RESOLUTION, integer=True)
        _number("--min-volume", self.min_volume, 0.0, 1.0, inclusive_high=False)
        if self.time is not None:
            _number("--time", self.time, -1e15, 1e15)
        given = {"--strength": self.strength, "--compressive-strength": self.compressive_strength,
                 "--shear-strength": self.shear_strength}
        if not self.glue and any(v is not None for v in given.values()):
            names = ", ".join(k for k, v in given.items() if v is not None)
            raise InputError(f"{names} only applies with glue; drop --no-glue or {names}")
        if self.glue:
            self.strengths()
        self._check_levels()
        self.delaunay_engine()
        if self.noise != 0.0:
            self.detail()
        else:
            defaults = BuildOptions()
            given = [f"--{f.replace('_', '-')}" for f in ("noise_frequency", "noise_octaves", "noise_roughness",
                                                          "noise_resolution") if getattr(self, f) != getattr(defaults, f)]
            if given:
                raise InputError(f"{', '.join(given)} only appl{'ies' if len(given) == 1 else 'y'} with --noise AMPLITUDE")
        return self

    def _check_levels(self) -> None:
        from .mechanics.levels import MAX_LEVELS

        _number("--levels", self.levels, 1, MAX_LEVELS, integer=True)
        if self.levels == 1:
            for name, value in (("--chunks", self.chunks), ("--level-strength", self.level_strength)):
                if value is not None:
                    raise InputError(f"{name} only applies with --levels 2 or more")
            return
        if not self.glue:
            raise InputError("--levels needs glue: chunks are shards glued together; drop --no-glue")
        if self.variants > 1:
            raise InputError("--levels and --variants cannot be combined yet; build each pattern on its own")
        n = len(self.sites) if self.sites is not None else self.n
        if self.chunks is not None:
            _number("--chunks", self.chunks, 2, max(2, n - 1), integer=True)
        if self.level_strength is not None:
            if len(self.level_strength) != self.levels:
                raise InputError(f"--level-strength needs {self.levels} values (one per level, level 1 first), "
                                 f"got {len(self.level_strength)}")
            for v in self.level_strength:
                _number("--level-strength", v, 0.0, 1e15, inclusive_low=False, inclusive_high=False)

    def level_strengths(self) -> tuple:
        """The ``bonds.Strength`` of each level's bonds, level 1 first: the glue's, its tensile
        strength replaced by the level's and its compressive and shear strengths scaled alike
        (every level the glue's own when ``level_strength`` is not given)."""
        from .mechanics.bonds import Strength

        base = self.strengths()
        given = self.level_strength or (base.tensile,) * self.levels
        return tuple(Strength(float(t), base.compressive * t / base.tensile, base.shear * t / base.tensile)
                     for t in given)

    def detail(self):
        """The cut-face ``detail.Noise`` (checked), or None without ``noise``."""
        from .geometry.detail import Noise

        if self.noise == 0.0:
            return None
        return Noise(self.noise, self.noise_frequency, self.noise_octaves, self.noise_roughness,
                     self.noise_resolution).check()

    def delaunay_engine(self) -> str:
        """The Delaunay engine ``engine`` resolves to here (``qhull`` or ``tetgen``), checked."""
        from .geometry.delaunay import resolve_engine

        return resolve_engine(self.engine)

    def strengths(self):
        """The glue's ``bonds.Strength`` (Pa), defaults filled in: those given, else the
        ``material``'s (its compressive and shear strengths scaled by a given tensile strength over
        its own, as the defaults keep their ratios to it), else the defaults."""
        from .mechanics.bonds import Strength

        if self.material is not None:
            from .mechanics.presets import preset

            p = preset(self.material)
            tensile = p.tensile if self.strength is None else self.strength
            if isinstance(tensile, bool) or not np.isfinite(tensile) or tensile <= 0:
                return Strength.from_options(tensile)  # refused there, with the option's name
            scale = tensile / p.tensile  # a given tensile strength scales the preset's others alike
            return Strength.from_options(tensile,
                                         p.compressive * scale if self.compressive_strength is None
                                         else self.compressive_strength,
                                         p.shear * scale if self.shear_strength is None else self.shear_strength)
        return Strength.from_options(self.strength, self.compressive_strength, self.shear_strength)

    def density_si(self) -> float | None:
        """kg/m^3: ``density``, else the ``material``'s, else None (the source's, or the default)."""
        if self.density is not None or self.material is None:
            return self.density
        from .mechanics.presets import preset

        return preset(self.material).density

    def record(self) -> dict:
        """The options as plain JSON values (given sites by their hash), for recording in an output;
        not ``engine``, which an output records as the engine it resolved to (``build.recorded_inputs``)."""
        out = {}
        for f in fields(self):
            if f.name == "engine":
                continue
            v = getattr(self, f.name)
            if f.name == "sites" and v is not None:
                v = "sha256:" + hashlib.sha256(np.asarray(v, dtype=np.float64).tobytes()).hexdigest()
            out[f.name] = list(v) if isinstance(v, tuple) else v
        return out

    def digest(self) -> str:
        """A short stable hash of ``record()``."""
        return hashlib.sha256(json.dumps(self.record(), sort_keys=True).encode()).hexdigest()[:16]


def build_options(n=50, *, sites=None, impact=None, level_strength=None, grain=None, **kwargs) -> BuildOptions:
    """``BuildOptions`` from ``build``'s arguments (arrays turned into tuples; given sites replace
    n), checked."""
    names = {f.name for f in fields(BuildOptions)}
    unknown = sorted(set(kwargs) - names)
    if unknown:
        raise InputError(f"unknown build option(s): {', '.join(unknown)}")
    if isinstance(sites, str):  # the command line's old --sites NAME is the API's method=
        raise InputError(f"sites= takes (n, 3) points; a site distribution is method={sites!r}")
    if sites is not None:
        sites = tuple(map(tuple, np.asarray(sites, dtype=np.float64).reshape(-1, 3).tolist()))
        n = None
    if impact is not None:
        impact = tuple(np.asarray(impact, dtype=np.float64).reshape(-1).tolist())
    if grain is not None:
        grain = tuple(np.asarray(grain, dtype=np.float64).reshape(-1).tolist())
    if isinstance(level_strength, str):  # the command line's comma list is the API's sequence
        raise InputError(f"level_strength= takes a sequence of pascals, one per level, got the string {level_strength!r}")
    if level_strength is not None:
        try:
            level_strength = tuple(np.asarray(level_strength, dtype=np.float64).reshape(-1).tolist())
        except (TypeError, ValueError):
            raise InputError(f"level_strength= takes numbers of pascals, one per level, got {level_strength!r}") from None
    return BuildOptions(n=n, sites=sites, impact=impact, level_strength=level_strength, grain=grain, **kwargs).check()

