"""Scenes: TOML files (SI units) describing bin, material, layers, excitation, model and run."""

from sim.scene.load import Scene, load_scene, named_scenes

__all__ = ["Scene", "load_scene", "named_scenes"]
