"""The bonds a stage's fixed joints stand for, in SI, for both glue models: a joint listed in a
``UsdFractureBondsAPI`` table takes the table's section and strengths (component by component); any
other joint is isotropic, from its own breakForce / breakTorque."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..geometry import rotations
from ..mechanics.stress import coulomb_friction, with_diagonals

#: a bond's shear (and torsion) stiffness relative to its axial (and bending) one: equal, as in the
#: rigid-body-spring networks of Voronoi cells that deform uniformly under a uniform strain (Bolander &
#: Saito 1998); with concrete's G = E / 2.4 a cube's bonds under self-weight stray further from a
#: column's loads (docs/design.md, Glue)
SHEAR_STIFFNESS = 1.0


@dataclass
class Bond:
    """One fixed joint as a bond (SI). a, b: the two shards (indices into ``ClusterModel.shards``);
    point (3,) where it acts and frame (3, 3) its axes as columns (normal from a to b, the face's
    principal axes), both in shard a's base frame; capacity (9,) N / N m and the friction coefficient,
    in ``stress.CAPACITY_COLUMNS`` order (inf: unbreakable that way); stiffness (6,) the weights of its
    local components;
    isotropic: a joint with only breakForce / breakTorque (|F| and |M| are compared, as PhysX does)."""

    path: str
    a: int
    b: int
    point: np.ndarray
    frame: np.ndarray
    capacity: np.ndarray
    stiffness: np.ndarray
    isotropic: bool
    broken: bool = False


def break_limits(desc, mpu: float, kpu: float) -> tuple[float, float]:
    """(force N, torque N m) of a joint's breakForce / breakTorque, from stage units:
    F_N = F_stage * kilogramsPerUnit * metersPerUnit, torque times metersPerUnit once more.
    A negative or NaN limit (the parser passes it on) means unbreakable that way."""
    force, torque = float(desc.breakForce) * kpu * mpu, float(desc.breakTorque) * kpu * mpu * mpu
    return (force if force >= 0 else math.inf), (torque if torque >= 0 else math.inf)


def bonds_from_joints(stage, found: list, shards: list, mpu: float, kpu: float) -> list:
    """A ``Bond`` per fixed joint ``found`` ((path, desc, body0, body1)). A joint listed in a
    ``UsdFractureBondsAPI`` table, with the break limits that table implies, takes the table's
    section and strengths (component by component); any other joint is isotropic, from its own
    breakForce / breakTorque (a user who edited a joint's limits gets what the joint says)."""
    index = {id(b): i for i, b in enumerate(shards)}
    tables = _bond_tables(stage, {str(p).rsplit("/", 1)[0] for p, _, _, _ in found}, mpu, kpu)
    out = []
    # body0's principal frames and the joints' anchors in them, all joints at once
    r0s = rotations.matrix(np.array([b0.principal for _, _, b0, _ in found], float).reshape(-1, 4))
    anchors = (np.array([desc.localPose0Position for _, desc, _, _ in found], float).reshape(-1, 3) * mpu
               - np.array([b0.com_local for _, _, b0, _ in found], float).reshape(-1, 3))
    points = np.einsum("nji,nj->ni", r0s, anchors)
    for (path, desc, b0, b1), r0, point in zip(found, r0s, points):
        force, torque = break_limits(desc, mpu, kpu)
        row = tables.get((b0.path, b1.path))
        sign = 1.0
        if row is None and (b1.path, b0.path) in tables:
            row, sign = tables[(b1.path, b0.path)], -1.0
        if row is not None and _limits_match(row, force, torque):
            n, e1 = sign * row["normal"], row["axis"]
            frame = r0.T @ np.stack([n, e1, sign * row["binormal"]], axis=1)  # body0 prim frame = the root's
            out.append(Bond(path, index[id(b0)], index[id(b1)], point, frame, row["capacity"], row["stiffness"],
                            False))
            continue
        lever = torque / force if 0 < force < math.inf and 0 < torque < math.inf else math.nan
        out.append(Bond(path, index[id(b0)], index[id(b1)], point, np.eye(3),
                        np.array([force, force, force, torque, torque, torque, 0.0, torque, torque]), np.array([lever]),
                        True))
    _isotropic_stiffness([b for b in out if b.isotropic])
    return out


def _limits_match(row, force, torque) -> bool:
    """The joint's breakForce / breakTorque are the ones its table row implies (float32 rounding)."""
    return (math.isclose(force, row["break_force"], rel_tol=1e-5) and
            math.isclose(torque, row["break_torque"], rel_tol=1e-5))


def _isotropic_stiffness(bonds: list) -> None:
    """Weights of isotropic bonds: the break force for forces, times the lever squared for moments
    (lever = breakTorque / breakForce; unbreakable ones get 1000x the strongest and the median lever)."""
    if not bonds:
        return
    force = np.array([b.capacity[0] for b in bonds])
    lever = np.array([b.stiffness[0] for b in bonds])
    finite = np.isfinite(force) & (force > 0)
    k = np.where(finite, force, force[finite].max() * 1e3 if finite.any() else 1.0)
    typical = np.nanmedian(lever) if np.isfinite(lever).any() else 0.1
    lever = np.where(np.isfinite(lever), lever, typical if np.isfinite(typical) else 0.1)
    for b, kk, w in zip(bonds, k, lever):
        b.stiffness = np.array([kk, kk, kk, kk * w * w, kk * w * w, kk * w * w])


def _bond_tables(stage, scopes: set, mpu: float, kpu: float) -> dict:
    """{(body0 path, body1 path): section data} from the ``UsdFractureBondsAPI`` tables among the
    joints' parent prims (SI: capacities N / N m, stiffness weights, break limits, normal, axis)."""
    out = {}
    for scope in scopes:
        prim = stage.GetPrimAtPath(scope)
        schemas = prim.GetMetadata("apiSchemas") if prim else None
        if schemas is None or "UsdFractureBondsAPI" not in schemas.GetAddedOrExplicitItems():
            continue

        def get(name):
            a = prim.GetAttribute(f"usdfracture:bonds:{name}")
            return a.Get() if a and a.HasAuthoredValue() else None

        bodies = prim.GetRelationship("usdfracture:bonds:bodies")
        paths = [str(p) for p in bodies.GetTargets()] if bodies else []
        pairs, area = get("shards"), get("area")
        normal, axis, moments, moduli = get("normal"), get("axis"), get("secondMoments"), get("sectionModuli")
        st, sc, ss, length = get("tensileStrength"), get("compressiveStrength"), get("shearStrength"), get("length")
        if any(x is None for x in (pairs, area, normal, axis, moments, moduli, st, sc, ss, length)) or not paths:
            continue
        pairs = np.array(pairs, int).reshape(-1, 2)
        if len(pairs) == 0 or pairs.max() >= len(paths):
            continue
        area = np.array(area, float) * mpu**2
        moments = np.array(moments, float).reshape(-1, 3) * mpu**4
        moduli = np.array(moduli, float).reshape(-1, 3) * mpu**3
        normal = np.array(normal, float).reshape(-1, 3)
        axis = np.array(axis, float).reshape(-1, 3)
        capacity = np.stack([st * area, sc * area, ss * area, st * moduli[:, 0], st * moduli[:, 1],
                             ss * moduli[:, 2], np.full(len(area), coulomb_friction(sc, ss))], axis=1)
        diagonal = get("diagonalModuli")  # absent from tables written before it: a rectangle's
        if diagonal is not None and len(diagonal) == len(area):
            capacity = np.c_[capacity, st * np.array(diagonal, float).reshape(-1, 2) * mpu**3]
        capacity = with_diagonals(capacity) * _level_scale(get("level"), get("levelTensileStrength"), st,
                                                           len(area))[:, None]
        capacity[:, 6] = coulomb_friction(sc, ss)  # a ratio: the same at every level's strength
        g = SHEAR_STIFFNESS
        length = np.maximum(np.array(length, float) * mpu, 1e-12)
        stiffness = st * np.stack([area, g * area, g * area, g * moments[:, 2], moments[:, 0], moments[:, 1]],
                                  1) / length[:, None]
        # what the joints say in stage units, computed as the builder did (float32 areas and moduli)
        force = np.minimum(capacity[:, 0], capacity[:, 2])
        torque = capacity[:, 3:6].min(axis=1)
        binormal = np.cross(normal, axis)  # the face's third axis, every row at once
        for k, (a, b) in enumerate(pairs.tolist()):
            out[(paths[a], paths[b])] = dict(capacity=capacity[k], stiffness=stiffness[k], normal=normal[k],
                                             axis=axis[k], binormal=binormal[k], break_force=force[k],
                                             break_torque=torque[k])
    return out


def _level_scale(level, level_tensile, tensile: float, count: int) -> np.ndarray:
    """(b,) each bond's strength over the table's: its level's tensile strength over the table's
    tensile strength (a levels build, ``mechanics.levels``), else 1. level: the table's
    ``usdfracture:bonds:level`` (b,) in 1 .. L, level_tensile its ``levelTensileStrength`` (L,) Pa."""
    if level is None or level_tensile is None or len(level) != count:
        return np.ones(count)
    level = np.asarray(level, np.int64)
    factor = np.asarray(level_tensile, np.float64) / tensile
    if level.min(initial=1) < 1 or level.max(initial=1) > len(factor):
        return np.ones(count)
    return factor[level - 1]
