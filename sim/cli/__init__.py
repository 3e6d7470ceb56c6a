"""Command-line interface: one module per subcommand (``add_args``, ``run``).

JSON output is strict (no ``NaN`` or ``Infinity`` tokens): :func:`json_line` refuses a
result that is not finite (a solver's answer: exit 3), :func:`json_text` writes a
non-finite recorded value (e.g. a failed run's last state) as ``null``.
"""

import json
import math

from sim.errors import NumericalError


def add_set_option(parser, example=""):
    """The ``--set KEY=VALUE`` option every subcommand taking a SCENE has (value in TOML syntax)."""
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a scene key, value in TOML syntax (repeatable)" + (f", e.g. {example}"
                                                                                          if example else ""))


def _is_numpy(value):
    """A numpy array or scalar (numpy is not imported here: the entry point loads nothing heavy)."""
    return type(value).__module__ == "numpy" and hasattr(value, "tolist")


def _plain(value):
    if _is_numpy(value):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


def json_line(out):
    """``out`` as one line of strict JSON (arrays as lists); a NaN or Infinity is a NumericalError."""
    try:
        return json.dumps(out, allow_nan=False, default=_plain)
    except ValueError:
        raise NumericalError("a result is not a finite number and cannot be written as JSON") from None


def finite_json(value):
    """``value`` with every non-finite float (and numpy array entry) replaced by None."""
    if _is_numpy(value):
        value = value.tolist()
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: finite_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite_json(v) for v in value]
    return value


def json_text(value, indent=None):
    """Strict JSON of recorded data: non-finite values become ``null``."""
    return json.dumps(finite_json(value), allow_nan=False, indent=indent)
