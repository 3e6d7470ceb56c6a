"""Environment for programs that run under Debian's own Python (YADE), not the project's.

Debian's ``yade`` runs on ``/usr/bin/python3`` with Debian's numpy. Started from inside
the project's virtual environment it would inherit ``VIRTUAL_ENV`` (IPython, which the
``yade`` launcher starts, then puts the venv's site-packages on ``sys.path``),
``PYTHONPATH``/``PYTHONHOME`` and the venv's ``bin`` on ``PATH``; the venv's scipy then
loads beside Debian's numpy 1.24 and fails (``No module named 'numpy.exceptions'``).
:func:`system_python_env` returns an environment that cannot see the venv.
"""

import os

#: variables that point a Python interpreter at another installation's packages
PYTHON_VARIABLES = ("VIRTUAL_ENV", "VIRTUAL_ENV_PROMPT", "PYTHONPATH", "PYTHONHOME", "PYTHONSTARTUP",
                    "PYTHONUSERBASE", "CONDA_PREFIX", "__PYVENV_LAUNCHER__")


def system_python_env(environ=None, **extra):
    """A copy of ``environ`` (default ``os.environ``) for Debian's Python.

    Drops :data:`PYTHON_VARIABLES`, removes the virtual environment's ``bin`` from
    ``PATH`` (the venv named by ``VIRTUAL_ENV``, or any ``PATH`` entry holding a
    ``pyvenv.cfg`` one level up), sets ``PYTHONNOUSERSITE=1`` and adds ``extra``.
    """
    env = dict(os.environ if environ is None else environ)
    venv = env.get("VIRTUAL_ENV")
    for name in PYTHON_VARIABLES:
        env.pop(name, None)
    kept = []
    for entry in env.get("PATH", "").split(os.pathsep):
        parent = os.path.dirname(os.path.abspath(entry)) if entry else ""
        in_venv = (venv and parent == os.path.abspath(venv)) or (
            parent and os.path.isfile(os.path.join(parent, "pyvenv.cfg")))
        if entry and not in_venv:
            kept.append(entry)
    env["PATH"] = os.pathsep.join(kept or ["/usr/local/bin", "/usr/bin", "/bin"])
    env["PYTHONNOUSERSITE"] = "1"
    env.update({k: str(v) for k, v in extra.items()})
    return env
