"""What OpenUSD's physics parser reads from a stage, in one place for every OpenUSD version.

``parse_stage`` returns the parser's descriptors grouped by kind (``"RigidBody"``, ``"MeshShape"``,
``"CubeShape"``, ``"Scene"``, ``"FixedJoint"``, ...), each a list of ``(path, desc)``.
"""
from __future__ import annotations

import warnings


def parse_stage(stage) -> dict[str, list]:
    """Run ``UsdPhysics.LoadUsdPhysicsFromRange`` (26.x: ``UsdPhysicsLoadStageFromPrimRange``)."""
    from pxr import Sdf, UsdPhysics

    load = getattr(UsdPhysics, "UsdPhysicsLoadStageFromPrimRange", None)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        if load is not None:
            result = load(stage, [Sdf.Path("/")])
        else:
            result = UsdPhysics.LoadUsdPhysicsFromRange(stage, ["/"])
    out: dict[str, list] = {}
    for kind, (paths, descs) in result.items():
        name = str(kind).split(".")[-1]
        out.setdefault(name, []).extend((str(p), d) for p, d in zip(paths, descs))
    return out


JOINT_KINDS = ("FixedJoint", "RevoluteJoint", "PrismaticJoint", "SphericalJoint", "DistanceJoint", "D6Joint",
               "CustomJoint")
