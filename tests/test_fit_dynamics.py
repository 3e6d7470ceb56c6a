"""`sim fit` on tables of the column's dynamics (modes, transmissibility) against known answers.

The tables are made here from independent references (the exact eigenvalues of a uniform
chain on its wall springs; a dense complex solve of the floor-driven chain), at known
parameters; the fit, started elsewhere, must find those parameters again.
"""

import math
import subprocess
import sys

import numpy as np
import pytest

from sim.errors import InputError
from sim.fit import fit
from sim.model.chain import build_chain
from sim.model.damping import build_damping
from sim.model.packing import spring_stiffness
from sim.scene.load import load_scene
from tests.test_wall import dense_floor_response

SETS = ['material.stiffness_law="uniform"', 'model.wall="elastic"', 'model.damping="viscous"', 'model.damping_reference="container"',
        "model.damping_ratio=0.1", "material.wall_stiffness=5e3", "layers.count=30"]
TRUE = {"material.unit_area_rigidity": 7.5e5, "material.wall_stiffness": 9.0e3, "model.damping_ratio": 0.2}


def _scene(values):
    return load_scene("wheat-model-bin", [*SETS, *(f"{k}={v!r}" for k, v in values.items())])


def _modes_table(path, values):
    sc = _scene(values)
    ch = build_chain(sc)
    s = spring_stiffness(values["material.unit_area_rigidity"], ch.theta[0])
    j = np.arange(1, 4)
    w2 = (2.0 * math.sqrt(s / ch.mass[0]) * np.sin((2 * j - 1) * math.pi / (2 * (2 * ch.n + 1)))) ** 2
    w2 += 4.0 * ch.thickness[0] * values["material.wall_stiffness"] / 0.15 / ch.mass[0]
    path.write_text("mode,frequency [Hz]\n" + "".join(f"{k},{float(math.sqrt(w) / (2 * math.pi))!r}\n"
                                                     for k, w in zip(j, w2)))
    return path


def _transmissibility_table(path, values):
    sc = _scene(values)
    ch = build_chain(sc)
    d = build_damping(sc, ch)
    rows = []
    for f, base in ((3.0, 3e-3), (5.0, 1e-3), (8.0, 5e-4), (12.0, 4e-4)):
        x = dense_floor_response(ch.mass, ch.stiffness, ch.ground, d.coefficient, 2 * math.pi * f, True)
        rows.append(f"{f!r},{base!r},{float(abs(x[0]) * base)!r}\n")
    path.write_text("frequency [Hz],base [m],top [m]\n" + "".join(rows))
    return path


def test_fit_recovers_the_stiffness_and_the_wall_from_the_modes(tmp_path):
    table = _modes_table(tmp_path / "modes.csv", TRUE)
    start = _scene({"material.unit_area_rigidity": 6e5, "material.wall_stiffness": 5e3})
    out = fit(start, [str(table)], ["material.unit_area_rigidity", "material.wall_stiffness"])
    for key in ("material.unit_area_rigidity", "material.wall_stiffness"):
        assert out["parameters"][key]["value"] == pytest.approx(TRUE[key], rel=1e-5), key
    assert out["histories"][0]["kind"] == "modes" and out["residual"]["rms"] < 1e-6


def test_fit_recovers_the_damping_from_the_transmissibility(tmp_path):
    table = _transmissibility_table(tmp_path / "t.csv", TRUE)
    start = _scene({"material.unit_area_rigidity": TRUE["material.unit_area_rigidity"],
                    "material.wall_stiffness": TRUE["material.wall_stiffness"], "model.damping_ratio": 0.1})
    out = fit(start, [str(table)], ["model.damping_ratio"])
    assert out["parameters"]["model.damping_ratio"]["value"] == pytest.approx(0.2, rel=1e-5)


@pytest.mark.parametrize("text,match", [
    ("mode,frequency\n1.5,3.0\n", "whole number"),
    ("mode,frequency [m]\n1,3.0\n", "must be in Hz"),
    ("frequency,base,top\n3.0,-1e-3,1e-3\n", "positive finite"),
    ("frequency,base,top\n", "no rows"),
    ("mode,frequency\n1,3.5\n2,7.0\n1,3.6\n", r"line 4: mode 1 is given again \(first at line 2\)"),
])
def test_bad_dynamics_table_is_refused_before_any_model(tmp_path, text, match):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(InputError, match=match):
        fit(_scene({}), [str(path)], ["material.wall_stiffness"])


def test_cli_bad_dynamics_table_exits_2_without_traceback(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("mode,frequency\n0,3.0\n")
    p = subprocess.run([sys.executable, "-m", "sim.cli.main", "fit", "wheat-model-bin", str(path), "--params",
                        "material.wall_stiffness", *sum((["--set", s] for s in SETS), [])],
                       capture_output=True, text=True)
    assert p.returncode == 2 and "Traceback" not in p.stderr and "bad.csv" in p.stderr
