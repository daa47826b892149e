"""UsdPhysics materials with PhysX's semantics, as far as PyBullet allows.

A stage written for PhysX means: two touching bodies use the *combination* of their materials'
coefficients, by each material's combine mode (``physxMaterial:frictionCombineMode`` /
``restitutionCombineMode``: average, the default, min, multiply or max; when the two differ, the
later in that list wins), static friction while the contact sticks and dynamic friction while it
slides. PyBullet has one friction coefficient per body and always multiplies the two bodies'
friction and restitution.

What the loader does about it:
- Each body gets the square root of its coefficient for average / min / max materials, and the
  coefficient itself for multiply ones: every pair of bodies of one material then gets exactly that
  material's value (sqrt(mu) * sqrt(mu) = mu), and multiply materials are exact with anything.
  Mixed pairs get the geometric mean instead of the arithmetic one (``pair_error`` says how far).
- Static against dynamic friction: a body whose material has two different coefficients is given
  its static one while it is (almost) at rest and its dynamic one while it moves
  (``FrictionSwitch``); PyBullet's solver then holds a resting contact up to the static limit and
  slides a moving one at the dynamic one.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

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


def body_value(value: float, mode: str) -> float:
    """What to give PyBullet (which multiplies two bodies' values) so that two bodies of this
    material combine to ``value``: its square root, or the value itself for multiply materials."""
    return value if mode == "multiply" else math.sqrt(max(value, 0.0))


def pair_error(a: Material, b: Material, *, static: bool = False) -> float:
    """Relative error of PyBullet's product against PhysX's combination for one pair's friction."""
    fa = a.static_friction if static else a.dynamic_friction
    fb = b.static_friction if static else b.dynamic_friction
    want = combine(fa, fb, a.friction_combine, b.friction_combine)
    got = body_value(fa, a.friction_combine) * body_value(fb, b.friction_combine)
    return abs(got - want) / want if want > 0 else abs(got)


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
        """items: (PyBullet body id, ``Material``, size m, velocity (3,) m/s, angular velocity (3,))."""
        from .quiet import pybullet

        pb = pybullet()
        for body_id, m, size, v, w in items:
            speed = max(math.sqrt(v[0] ** 2 + v[1] ** 2 + v[2] ** 2),
                        math.sqrt(w[0] ** 2 + w[1] ** 2 + w[2] ** 2) * max(size, 1e-6))
            was = self.resting.get(body_id, True)
            # hysteresis: a resting body starts to slide above rest_speed, a sliding one sticks
            # again below a quarter of it (solver noise at the threshold would toggle it every step)
            resting = speed < (self.rest_speed if was else 0.25 * self.rest_speed)
            if resting != was:
                self.resting[body_id] = resting
                mu = m.static_friction if resting else m.dynamic_friction
                pb.changeDynamics(body_id, -1, lateralFriction=body_value(mu, m.friction_combine),
                                  physicsClientId=self.client)
