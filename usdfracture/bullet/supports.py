"""Static supports an asset can rest on in a PyBullet scene: ``setup(scene)`` callables for
``simulate.run``-style runs (the bench's structures and the tests' closed-form statics share them)."""
from __future__ import annotations


def knife_edges(span: float, height: float, width: float = 0.02):
    """setup(scene): two static supports whose tops meet a beam's underside (the beam ``height`` m
    thick, centred at the origin) at x = +-span / 2."""

    def setup(scene):
        from .quiet import pybullet

        pb = pybullet()
        for x in (-span / 2, span / 2):
            shape = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[width / 2, 0.5, 0.25], physicsClientId=scene.client)
            body = pb.createMultiBody(0, shape, basePosition=[x, 0, -height / 2 - 0.25], physicsClientId=scene.client)
            pb.changeDynamics(body, -1, collisionMargin=0.0, physicsClientId=scene.client)
            scene.static_ids.append(body)

    return setup


def on_ground(scene) -> None:
    """setup(scene): a ground plane under the asset, every pair touching with friction 1."""
    from .materials import Material
    from .simulate import add_ground, set_friction

    add_ground(scene, material=Material(1.0, 1.0, 0.0))
    set_friction(scene, 1.0)
