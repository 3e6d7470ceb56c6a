"""Fit scene parameters to measured settlement: whole histories and protocol tables (``sim fit``).

>>> from sim.fit import fit                                               # doctest: +SKIP
>>> scene = sim.load_scene("wheat-model-bin", overrides={"layers.count": 10})
>>> r = fit(scene, ["run.h5"], ["material.unit_area_rigidity", "model.relaxation_time"])
>>> r["parameters"]["model.relaxation_time"]["value"], r["residual"]["rms"], r["runs"]

Method. ``scipy.optimize.least_squares`` (trust-region reflective, bounds) on whole
settlement histories, not only their end values: for each data file the model is run
in memory (:func:`sim.api.run`, quiet) and its ``settlement`` observable is
interpolated at the file's record times; the residuals are ``(model - data) / scale``
with ``scale`` the file's largest ``|settlement|``, so files of different size weigh
alike (:mod:`sim.fit.solve`). Standard errors come from the Jacobian at the solution,
``cov = inv(J^T J) 2 cost / (m - p)``, in the keys' own units.

Parameters are any dotted scene keys that hold one real number (``material.unit_area_rigidity``,
``model.relaxation_time``, a ``[compaction]`` key, ...); start = the scene's value
after ``--set``, bounds = the schema's range unless narrowed (:mod:`sim.fit.parameters`).

Conditions. Each history gives the model its own conditions, read from its stored scene
(``/scene`` attr ``toml``, written by ``sim run`` and by the YADE scripts): the
``[excitation]`` keys it states (type, frequency, amplitude, ...; a YADE ``gamma``
becomes ``amplitude = gamma g / (2 pi f)^2``) and ``run.duration`` replace the
scene's; the rest of the scene (bin, material, layers, model) is the SCENE's. Only the
records within ``0 <= t <= run.duration`` are compared (a YADE history's rest after
the vibration is not). A ``*.csv`` table of protocol points (``amplitude,settlement``,
m) needs a steps scene: the model runs the table's amplitudes as its steps (with the
scene's frequency, ramp and hold) and its settlement at the end of each step is
compared. ``match=False`` (``--no-match``) runs the scene as is: histories are
compared where the scene's run covers them, and a table by interpolating the scene's
per-step settlement in amplitude.

The column's measured dynamics are targets too: a ``*.csv`` table of natural
frequencies (``mode,frequency``, Hz) or of transmissibility (``frequency,base,top``,
Hz, m, m, as Table 6-2) is compared with ``sim modes`` / the top / floor amplitude
ratio of ``sim steady`` (method banded), in logarithms (:mod:`sim.fit.targets`).
"""

from sim.fit.fragment import fragment_toml
from sim.fit.solve import DEFAULT_MAX_RUNS, FitError, fit
from sim.fit.targets import DYNAMICS_TABLES

__all__ = ["DEFAULT_MAX_RUNS", "DYNAMICS_TABLES", "FitError", "fit", "fragment_toml"]
