"""UsdPhysics materials with PhysX's semantics, as far as PyBullet allows.

A stage written for PhysX means: two touching bodies use the *combination* of their materials'
coefficients, by each material's combine mode (``physxMaterial:frictionCombineMode`` /
``restitutionCombineMode``: average, the default, min, multiply or max; when the two differ, the
later in that list wins), static friction while the contact sticks and dynamic friction while it
slides. PyBullet has one friction coefficient per body and always multiplies the two bodies'
friction and restitution.

What the loader does about it:
- Each material gets one value per coefficient (static friction, dynamic friction, restitution)
  such that the products over the pairs of materials that can touch in the scene are PhysX's
  combinations (``pair_values``: least squares in logarithms, log x_i + log x_j = log c_ij): two
  materials that touch each other and themselves are exact whatever their modes (0.2 on 0.8
  slides at 0.5 by average, 0.2 by min, 0.8 by max), and so is a third that touches only one of
  them; beyond that PyBullet cannot hold every pair, and the loader warns with the worst pair's
  error (``MaterialValues.error``).
- Static against dynamic friction: a body whose material has two different coefficients is given
  its static one while it is (almost) at rest and its dynamic one while it moves
  (``FrictionSwitch``); PyBullet's solver then holds a resting contact up to the static limit and
  slides a moving one at the dynamic one.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

COMBINE_MODES = ("average", "min", "multiply", "max")  #: PhysX's order: the later of two wins
DEFAULT_FRICTION = 0.5  #: PhysX's default material (static and dynamic), used where none is bound


@dataclass(frozen=True)
class Material:
    """A physics material's coefficients and combine modes (dimensionless)."""

    static_friction: float = DEFAULT_FRICTION
    dynamic_friction: float = DEFAULT_FRICTION
    restitution: float = 0.0
    friction_combine: str = "average"
    restitution_combine: str = "average"


DEFAULT_MATERIAL = Material()


def read_material(prim) -> Material:
    """The ``Material`` of a prim with ``PhysicsMaterialAPI`` (and PhysX's combine modes, if authored)."""
    from pxr import UsdPhysics

    api = UsdPhysics.MaterialAPI(prim)

    def value(attr, default):
        v = attr.Get() if attr else None
        return float(v) if v is not None and math.isfinite(float(v)) and float(v) >= 0 else default

    def mode(name):
        a = prim.GetAttribute(f"physxMaterial:{name}CombineMode")
        v = str(a.Get()) if a and a.HasAuthoredValue() else "average"
        return v if v in COMBINE_MODES else "average"

    dynamic = value(api.GetDynamicFrictionAttr(), DEFAULT_FRICTION)
    return Material(static_friction=value(api.GetStaticFrictionAttr(), dynamic), dynamic_friction=dynamic,
                    restitution=value(api.GetRestitutionAttr(), 0.0),
                    friction_combine=mode("friction"), restitution_combine=mode("restitution"))


def combine(a: float, b: float, mode_a: str, mode_b: str) -> float:
    """PhysX's pair value of coefficients a, b with the materials' combine modes."""
    mode = COMBINE_MODES[max(COMBINE_MODES.index(mode_a), COMBINE_MODES.index(mode_b))]
    return {"average": 0.5 * (a + b), "min": min(a, b), "multiply": a * b, "max": max(a, b)}[mode]


#: a coefficient below this is solved as this (logarithms of zero): its products stay below 1e-3
TINY_COEFFICIENT = 1e-6
COEFFICIENTS = ("static_friction", "dynamic_friction", "restitution")


def pair_values(materials: list, pairs: np.ndarray, name: str) -> tuple[np.ndarray, float]:
    """(values (k,), worst relative error): what to give PyBullet for each of k ``materials`` so
    that the product of two materials' values is PhysX's combination of their coefficient ``name``
    (one of ``COEFFICIENTS``) for every pair that can touch, ``pairs`` (p, 2) indices into materials
    (a material with itself included where two of its bodies can touch), least squares in
    logarithms where not all can hold. A material in no pair gets its coefficient's square root."""
    coeff = np.array([getattr(m, name) for m in materials], float)
    modes = [m.restitution_combine if name == "restitution" else m.friction_combine for m in materials]
    pairs = np.asarray(pairs, int).reshape(-1, 2)
    want = np.array([combine(coeff[i], coeff[j], modes[i], modes[j]) for i, j in pairs.tolist()])
    log_x = 0.5 * np.log(np.maximum(coeff, TINY_COEFFICIENT))
    if len(pairs):
        a = np.zeros((len(pairs), len(materials)))
        np.add.at(a, (np.arange(len(pairs)), pairs[:, 0]), 1.0)
        np.add.at(a, (np.arange(len(pairs)), pairs[:, 1]), 1.0)
        rhs = np.log(np.maximum(want, TINY_COEFFICIENT)) - a @ log_x
        log_x = log_x + np.linalg.lstsq(a, rhs, rcond=None)[0]  # the least change from the square roots
    values = np.exp(log_x)
    values[coeff <= TINY_COEFFICIENT] = 0.0
    if not len(pairs):
        return values, 0.0
    got = values[pairs[:, 0]] * values[pairs[:, 1]]
    error = np.abs(got - want) / np.maximum(want, 1e-3)
    return values, float(error.max())


def touching_pairs(dynamic: np.ndarray, static: np.ndarray) -> np.ndarray:
    """(p, 2) the pairs of materials (i <= j) whose bodies can touch: at least one of the two bodies
    dynamic. dynamic, static: (k,) counts of each material's dynamic and static bodies."""
    k = len(dynamic)
    i, j = np.triu_indices(k)
    same = i == j
    cross_ok = (dynamic[i] > 0) & (dynamic[j] + static[j] > 0) | (dynamic[j] > 0) & (dynamic[i] + static[i] > 0)
    self_ok = (dynamic[i] >= 2) | (dynamic[i] >= 1) & (static[i] >= 1)
    keep = np.where(same, self_ok, cross_ok)
    return np.stack([i[keep], j[keep]], axis=1)


@dataclass(frozen=True)
class MaterialValues:
    """What PyBullet is given for each material of a scene: {Material: (static friction, dynamic
    friction, restitution)}, and the worst relative error left on any pair that can touch, per
    coefficient (0 where every pair is PhysX's combination exactly)."""

    values: dict
    error: dict


def material_values(dynamic: list, static: list) -> MaterialValues:
    """``MaterialValues`` for a scene whose dynamic bodies are made of ``dynamic`` and static ones of
    ``static`` (one ``Material`` per body)."""
    materials = sorted(set(dynamic) | set(static), key=repr)
    index = {m: k for k, m in enumerate(materials)}
    counts = np.zeros((2, len(materials)), int)
    for row, group in enumerate((dynamic, static)):
        for m in group:
            counts[row, index[m]] += 1
    pairs = touching_pairs(counts[0], counts[1])
    solved, error = {}, {}
    for name in COEFFICIENTS:
        solved[name], error[name] = pair_values(materials, pairs, name)
    return MaterialValues({m: tuple(float(solved[n][k]) for n in COEFFICIENTS) for m, k in index.items()}, error)


class FrictionSwitch:
    """Static friction for resting bodies, dynamic for moving ones, for the bodies whose material
    has two different coefficients. Every body starts with its static coefficient (``Body.friction``);
    ``update`` after each step changes only the bodies whose state changed (one ``changeDynamics``
    each). A body at rest starts to slide once its centre of mass moves faster than ``rest_speed``
    m/s (or it turns faster than that over its size), and sticks again below a quarter of it."""

    def __init__(self, client: int, rest_speed: float = 1e-3):
        self.client = client
        self.rest_speed = rest_speed
        self.resting: dict[int, bool] = {}

    def update(self, items) -> None:
        """items: (PyBullet body id, (static, dynamic) friction values to give PyBullet, size m,
        velocity (3,) m/s, angular velocity (3,))."""
        from .quiet import pybullet

        pb = pybullet()
        for body_id, (static, dynamic), size, v, w in items:
            speed = max(math.sqrt(v[0] ** 2 + v[1] ** 2 + v[2] ** 2),
                        math.sqrt(w[0] ** 2 + w[1] ** 2 + w[2] ** 2) * max(size, 1e-6))
            was = self.resting.get(body_id, True)
            # hysteresis: a resting body starts to slide above rest_speed, a sliding one sticks
            # again below a quarter of it (solver noise at the threshold would toggle it every step)
            resting = speed < (self.rest_speed if was else 0.25 * self.rest_speed)
            if resting != was:
                self.resting[body_id] = resting
                pb.changeDynamics(body_id, -1, lateralFriction=static if resting else dynamic,
                                  physicsClientId=self.client)
