"""Figures of a sweep index (sim.sweep.plot): units on every axis, every sampled key shown."""

import re

import numpy as np
import pytest

from sim.sweep import sweep
from sim.sweep.index import read_sweep
from sim.sweep.plot import plot_sweep

SHORT = ["run.duration=0.05"]
#: an axis label with its unit in brackets
UNIT = re.compile(r"^.+ \[[^\]]+\]$")


def _labels(fig):
    """Every axis label of a figure: x and y of each axes (colour bars give their one label)."""
    labels = []
    for ax in fig.axes:
        labels += [label for label in (ax.get_xlabel(), ax.get_ylabel()) if label or ax.get_label() != "<colorbar>"]
    return labels


@pytest.fixture(scope="module")
def grid(tmp_path_factory):
    out = tmp_path_factory.mktemp("grid") / "map.h5"
    sweep("wheat-model-bin-thesis", out, grids=[("excitation.amplitude", [2e-4, 4e-4]), ("excitation.frequency", [25.0, 30.0])],
          sets=SHORT)
    return out


@pytest.fixture(scope="module")
def samples(tmp_path_factory):
    out = tmp_path_factory.mktemp("samples") / "band.h5"
    sweep("wheat-model-bin-thesis", out, samples=6,
          dists=[("material.unit_area_rigidity", "normal", 6.63e5, 5e4),
                 ("material.friction_angle", "uniform", 22.0, 28.0)],
          sets=SHORT)
    return out


def test_map_axes_say_their_units_and_ticks_are_in_them(grid):
    fig, kind = plot_sweep(grid)
    assert kind == "map"
    ax = fig.axes[0]
    assert ax.get_xlabel() == "excitation.amplitude [mm]" and ax.get_ylabel() == "excitation.frequency [Hz]"
    assert [tick.get_text() for tick in ax.get_xticklabels()] == ["0.2", "0.4"]  # 2e-4 m, 4e-4 m
    assert [tick.get_text() for tick in ax.get_yticklabels()] == ["25", "30"]
    assert fig.axes[1].get_ylabel() == "final settlement [mm]"  # the colour bar


def test_samples_show_every_dist_key_and_a_labelled_histogram(samples):
    fig, kind = plot_sweep(samples)
    assert kind == "samples"
    table = read_sweep(samples)
    *scatter, hist = fig.axes
    assert [ax.get_xlabel() for ax in scatter] == ["material.unit_area_rigidity [N/m per m^2]",
                                                   "material.friction_angle [deg]"]
    for ax, key in zip(scatter, ["material.unit_area_rigidity", "material.friction_angle"]):
        (line,) = ax.get_lines()
        np.testing.assert_array_equal(np.sort(line.get_xdata()), np.sort(table["parameters"][key]))
    assert hist.get_xlabel() == "final settlement [mm]" and hist.get_ylabel() == "points (count)"
    assert all(UNIT.match(label) or label == "points (count)" for label in _labels(fig))
