"""PyBullet side: load any UsdPhysics stage, simulate it, bake the motion, verify an asset."""
from .loader import Body, LoaderWarning, Scene, load

__all__ = ["Body", "LoaderWarning", "Scene", "load"]
