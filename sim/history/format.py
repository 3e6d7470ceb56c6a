"""Constants of the HDF5 history format, shared by sim's writer and reader and the YADE scripts.

The layout follows H5MD (see the README, "History files"): the root carries ``format`` and
``format_version``; every observable is a ``step``/``time``/``value`` triplet under
``/observables/<name>``, all sharing one ``step``/``time`` pair (hard links to the
datasets of one group); ``value`` carries a ``unit`` attribute.

This module imports nothing, not even from the standard library: the YADE scripts in
``yade_scripts/`` run under Debian's own Python, cannot import ``sim``, and load this
one file by path (``yade_scripts/dem_history.py``), so both writers use the same
constants. ``tests/test_yade_history.py`` checks that they do.
"""

#: value of the root ``format`` attribute
FORMAT = "sim-history"
#: the format's version (root ``format_version``); a reader reads versions up to its own
FORMAT_VERSION = 1
#: root attributes every writer sets
ROOT_ATTRS = ("format", "format_version", "creator", "created", "status", "complete")
#: values of the root ``status`` attribute
STATUSES = ("running", "complete", "interrupted", "failed")
#: group of the resolved scene, with these attributes
SCENE_GROUP = "scene"
SCENE_ATTRS = ("toml", "source")
#: group of the observables; each ``/observables/<name>`` holds the triplet
OBSERVABLES_GROUP = "observables"
TRIPLET = ("step", "time", "value")
#: HDF5 dtypes of ``step`` and ``time`` (``value`` is float64 too)
STEP_DTYPE = "int64"
TIME_DTYPE = "float64"
VALUE_DTYPE = "float64"
#: attribute naming a dataset's unit, and the unit of ``time``
UNIT_ATTR = "unit"
TIME_UNIT = "s"
#: the observable whose group owns the shared ``step``/``time`` pair (when written)
SHARED_OWNER = "settlement"

#: group of the YADE histories' run metadata and measured states
YADE_GROUP = "yade"
#: observables of the YADE histories, name -> unit, in the order they are written
#: (``energy_kinetic`` is the whole bed's, J; sim's layered histories write it per
#: unit area, J/m^2)
YADE_OBSERVABLES = {
    "settlement": "m",
    "floor_displacement": "m",
    "surface_height": "m",
    "solid_fraction": "1",
    "structure_angle_mean": "deg",
    "structure_angle_median": "deg",
    "structure_angle_load_weighted": "deg",
    "coordination_number": "1",
    "energy_kinetic": "J",
    "unbalanced_force": "1",
}
#: of those, the ones only ``deposit.py`` writes
YADE_DEPOSIT_ONLY = ("unbalanced_force",)
