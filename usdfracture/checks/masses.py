"""Every rigid body's authored mass properties against its own geometry (``verify`` runs these).

A shard's ``physics:mass``, ``centerOfMass``, ``diagonalInertia`` and ``principalAxes`` are
derived numbers: the integrals of its render mesh (as stored, float32 points) times the density
its fracture root records (``usdfracture:density``, stage units). Comparing them with the total of
the authored masses, as the physics checks do, cannot see a damaged shard: here each body is
integrated again from its mesh and compared, and any non-finite or negative authored value of any
rigid body (ours or not) fails.

Tolerances (float32 storage is ~6e-8 relative; these leave room for that and nothing like damage):
- mass: ``MASS_TOLERANCE`` relative to density x mesh volume;
- centre of mass: ``COM_TOLERANCE`` of the shard's size (its bounding-box diagonal) plus float32's
  rounding of the coordinate itself;
- inertia: the tensor rebuilt from ``diagonalInertia`` and ``principalAxes`` against the mesh's, by
  ``INERTIA_TOLERANCE`` relative (Frobenius norm), so shards with equal moments (any axes) pass.
"""
from __future__ import annotations

import numpy as np

from .report import check

MASS_TOLERANCE = 1e-5
COM_TOLERANCE = 1e-5
INERTIA_TOLERANCE = 1e-4
_F32 = float(np.finfo(np.float32).eps)


def mass_property_checks(stage) -> list:
    """Checks (dicts: name, value, limit, ok, note) of every rigid body's authored mass properties:
    all finite and non-negative; and for the shards of each fracture root, mass, centre of mass and
    inertia against their render mesh and the root's recorded density."""
    from pxr import Usd, UsdPhysics

    bodies = [p for p in stage.Traverse(Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate))
              if p.HasAPI(UsdPhysics.RigidBodyAPI) and p.HasAPI(UsdPhysics.MassAPI)]
    bad = [(p, what) for p in bodies for what in _bad_values(p)]
    checks = [check("mass properties finite", len(bad), 0, not bad,
                     f"{bad[0][0].GetPath()}: {bad[0][1]}" if bad else f"{len(bodies)} bodies' authored mass, centre "
                     "of mass and inertia")]
    broken = {p.GetPath() for p, _ in bad}
    for root in _roots(stage):
        checks += _shard_checks(root, broken)
    return checks


def _roots(stage) -> list:
    from ..usd.info import fracture_roots

    return fracture_roots(stage)


def _bad_values(prim) -> list:
    """What is wrong with a body's authored mass properties: non-finite or negative values."""
    from pxr import UsdPhysics

    api = UsdPhysics.MassAPI(prim)
    wrong = []
    for name, attr, sign in (("mass", api.GetMassAttr(), True), ("density", api.GetDensityAttr(), True),
                             ("centerOfMass", api.GetCenterOfMassAttr(), False),
                             ("diagonalInertia", api.GetDiagonalInertiaAttr(), True),
                             ("principalAxes", api.GetPrincipalAxesAttr(), False)):
        if not attr.HasAuthoredValue():
            continue
        value = attr.Get()
        v = np.array([value.GetReal(), *value.GetImaginary()] if name == "principalAxes" else value, dtype=float)
        v = np.atleast_1d(v)
        if not np.all(np.isfinite(v)):
            wrong.append(f"{name} is not finite ({value})")
        elif sign and np.any(v < 0):
            wrong.append(f"{name} is negative ({value})")
        elif name == "principalAxes" and not np.any(v):
            wrong.append("principalAxes is the zero quaternion")
    return wrong


def _shard_checks(root, broken: set) -> list:
    """Mass, centre of mass and inertia of each shard under ``root`` against its mesh."""
    from ..usd.info import shard_meshes

    density_attr = root.GetAttribute("usdfracture:density")
    density = density_attr.Get() if density_attr and density_attr.HasAuthoredValue() else None
    shards = [(b, m) for b, m in shard_meshes(root) if b.GetPath() not in broken]
    if not shards or density is None:
        return []
    volume, com, inertia, size = _bodies(shards, *_integrals(shards))
    bodies = list(dict.fromkeys(b for b, _ in shards))  # one row per body: a chunk's shards are one
    mass, a_com, a_inertia = _authored(bodies)
    path = root.GetPath()
    expected = float(density) * volume
    mass_err = np.abs(mass - expected) / np.maximum(np.abs(expected), np.finfo(float).tiny)
    com_err = np.linalg.norm(a_com - com, axis=1) / (COM_TOLERANCE * size + 4 * _F32 * np.abs(com).max(axis=1)
                                                    + np.finfo(float).tiny)
    tensor = float(density) * inertia
    inertia_err = np.linalg.norm(a_inertia - tensor, axis=(1, 2)) / np.maximum(
        np.linalg.norm(tensor, axis=(1, 2)), np.finfo(float).tiny)
    names = [b.GetName() for b in bodies]

    def worst(name, err, limit, what):
        k = int(np.argmax(err))
        return check(name, float(err[k]), limit, bool(np.all(err <= limit)),
                      f"{path}: worst {names[k]}, {what}")

    return [worst("shard mass relative error", mass_err, MASS_TOLERANCE,
                  f"authored {mass[int(np.argmax(mass_err))]:.6g} against density {float(density):.6g} x its mesh"),
            worst("shard centre of mass error (of its limit)", com_err, 1.0,
                  f"against its mesh (limit {COM_TOLERANCE:g} of the shard's size)"),
            worst("shard inertia relative error", inertia_err, INERTIA_TOLERANCE,
                  "diagonalInertia and principalAxes against its mesh x the density")]


def _bodies(shards, volume, com, inertia, size):
    """The per-mesh integrals (``_integrals``) of ``shards`` [(body, mesh)] summed per body, in the
    order bodies first appear: a chunk body's are the union of its shards' (parallel-axis sum)."""
    from ..geometry.mass import union_mass_properties

    order = {b: k for k, b in enumerate(dict.fromkeys(b for b, _ in shards))}
    group = np.array([order[b] for b, _ in shards], np.int64)
    total, centre, tensor = union_mass_properties(volume, com, inertia, group, len(order))
    largest = np.zeros(len(order))
    np.maximum.at(largest, group, size)  # a chunk's size: its largest shard's, the stricter bound
    return total, centre, tensor, largest


def _integrals(shards):
    """(volume (n,), centre of mass (n, 3), unit-density inertia about it (n, 3, 3), size (n,)) of
    each shard's render mesh, in its body's frame."""
    from pxr import Usd, UsdGeom

    from ..geometry.mass import polyhedra_mass_properties
    from ..geometry.polygons import fan_triangles_of_counts

    cache = UsdGeom.XformCache(Usd.TimeCode.Default())
    points, tris, owner, origins, size, base = [], [], [], [], [], 0
    for k, (body, mesh) in enumerate(shards):
        m = UsdGeom.Mesh(mesh)
        p = np.asarray(m.GetPointsAttr().Get(), dtype=np.float64).reshape(-1, 3)
        if mesh != body:  # a detailed shard: its render Mesh in the body's frame
            rel = np.array(cache.GetLocalToWorldTransform(mesh)) @ np.linalg.inv(
                np.array(cache.GetLocalToWorldTransform(body)))
            p = p @ rel[:3, :3] + rel[3, :3]
        t, _ = fan_triangles_of_counts(m.GetFaceVertexCountsAttr().Get(), m.GetFaceVertexIndicesAttr().Get())
        points.append(p)
        tris.append(t + base)
        owner.append(np.full(len(t), k))
        origins.append(p.mean(axis=0) if len(p) else np.zeros(3))
        size.append(float(np.linalg.norm(np.ptp(p, axis=0))) if len(p) else 0.0)
        base += len(p)
    volume, com, inertia = polyhedra_mass_properties(np.vstack(points), np.vstack(tris), np.concatenate(owner),
                                                     len(shards), np.array(origins))
    return volume, com, inertia, np.array(size)


def _authored(bodies):
    """(mass (n,), centre of mass (n, 3), inertia tensor (n, 3, 3)) as authored on each of n bodies
    (missing values as NaN, which fail)."""
    from pxr import UsdPhysics

    from ..geometry.rotations import matrix

    n = len(bodies)
    mass, com, diag, quat = np.full(n, np.nan), np.full((n, 3), np.nan), np.full((n, 3), np.nan), np.zeros((n, 4))
    quat[:, 0] = 1.0
    for k, body in enumerate(bodies):
        api = UsdPhysics.MassAPI(body)
        for attr, out in ((api.GetMassAttr(), mass), (api.GetCenterOfMassAttr(), com),
                          (api.GetDiagonalInertiaAttr(), diag)):
            if attr.HasAuthoredValue():
                out[k] = attr.Get()
        q = api.GetPrincipalAxesAttr()
        if q.HasAuthoredValue():
            v = q.Get()
            quat[k] = [v.GetReal(), *v.GetImaginary()]
    r = matrix(quat)
    return mass, com, np.einsum("nij,nj,nkj->nik", r, diag, r)
