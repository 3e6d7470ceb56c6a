"""Python API of the modal solvers: ``sim.modes(scene, ...)``, what ``sim modes`` prints.

Natural frequencies, mass-normalised shapes and the heights of their amplitude
peaks (Ch. 6, Eq. 6-1..6-3, Appendix C, D) of a scene's chain, with every option
checked here so that Python callers and the command line share one set of errors.
"""

import numpy as np

from sim.checks import check_choice, check_int, check_tol
from sim.errors import InputError
from sim.model.chain import build_chain
from sim.model.eigen import check_count, natural_modes
from sim.modes.checks import as_scene
from sim.modes.inverse import THESIS_MAX_ITER, THESIS_TOL, inverse_superposition
from sim.modes.shapes import peak_heights

#: method name -> solver(mass, stiffness, count, **options) -> Modes
METHODS = {
    "lapack": natural_modes,
    "inverse-superposition": inverse_superposition,
}

#: methods that take ``tol`` and ``max_iter``
ITERATIVE = ("inverse-superposition",)


def modes(scene, count=3, method="lapack", tol=THESIS_TOL, max_iter=THESIS_MAX_ITER):
    """Lowest natural modes of a scene's layer chain.

    Parameters
    ----------
    scene : Scene, str or dict  a loaded scene, a named scene, a path to a .toml file or a scene dict
    count : int  number of modes, in [1, n_layers]
    method : "lapack" | "inverse-superposition"  (Sec. 6.3, Appendix C)
    tol : float  inverse superposition: relative eigenvalue change that ends the
        iteration (Eq. 6-16); default Appendix C's 0.005. Checked for every method.
    max_iter : int  inverse superposition: solves per mode; default Appendix C's 30

    Returns
    -------
    dict
        ``scene`` (name), ``method``, ``n_layers``,
        ``frequencies`` : ndarray, shape (count,)  Hz, ascending;
        ``shapes`` : ndarray, shape (count, n_layers)  mass-normalised
        (phi^T M phi = 1, 1/sqrt(kg/m^2); raw chain 1/sqrt(kg)), top layer first,
        bottom layer positive;
        ``peaks`` : list of ndarray  per mode, heights above the floor of its
        amplitude peaks, lowest first (layer upper faces, Appendix D);
        ``peak_unit`` : "m", or "layer spacings" for a raw ``[chain]`` without geometry;
        for inverse superposition also ``iterations`` (ndarray of int) and
        ``converged`` (ndarray of bool), per mode.

    Raises
    ------
    InputError  an option out of its range; SceneError  an invalid scene
    """
    scene = as_scene(scene)
    check_choice("--method", method, tuple(METHODS))
    tol = check_tol(tol)
    max_iter = check_int("--max-iter", max_iter)
    chain = build_chain(scene)
    count = check_count(count, chain.n)
    options = {"tol": tol, "max_iter": max_iter} if method in ITERATIVE else {}
    if chain.ground is not None:
        if method != "lapack":
            raise InputError(f"--method {method} solves the thesis' chain (Appendix C); a scene with "
                             f'`model.wall` = "{scene.get("model.wall")}" needs --method lapack')
        options["ground"] = chain.ground
    found = METHODS[method](chain.mass, chain.stiffness, count, **options)
    out = {"scene": scene.name, "method": method, "n_layers": chain.n, "frequencies": found.frequencies,
           "shapes": found.shapes, "peaks": [np.asarray(p) for p in peak_heights(chain, found.shapes)],
           "peak_unit": "layer spacings" if chain.height is None else "m"}
    if found.iterations is not None:
        out["iterations"] = found.iterations
        out["converged"] = found.converged
    return out
