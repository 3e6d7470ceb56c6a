"""The scene argument of the solvers' Python API (:func:`as_scene`), and the option checks of
:mod:`sim.checks` under their former home.
"""

from sim.checks import check_choice, check_int, check_key, check_number, check_tol, describe_range
from sim.scene.load import Scene, load_scene, scene_from_dict

__all__ = ["as_scene", "check_choice", "check_int", "check_key", "check_number", "check_tol", "describe_range"]


def as_scene(scene):
    """A :class:`sim.scene.load.Scene` as is; a named scene, a path or a dict loaded (SceneError if invalid)."""
    if isinstance(scene, Scene):
        return scene
    return scene_from_dict(scene) if isinstance(scene, dict) else load_scene(scene)
