"""The wheat page's analysis (validation/wheat_report.py) against independent references, on the quick page
that tests/test_run_all.py checks (made once per session by ``quick_page``)."""

import numpy as np
import pytest

from conftest import quick_page

pytestmark = pytest.mark.quick_page("wheat_bin.md")


@pytest.fixture(scope="module")
def res():
    return quick_page("wheat_bin.md").result


def test_the_time_domain_gives_the_steady_solves_transmissibility(res):
    """The shipped model's Table 6-2 ratios stepped in time (the alternatives' first row) against the
    frequency-domain banded solve: two methods, one linear model (the contact stays closed at these
    amplitudes)."""
    stepped = np.array(res["alternatives"][0]["ratios"])
    np.testing.assert_allclose(stepped, res["t62"], rtol=0.02)


def test_friction_dampers_against_the_container_lock_the_column(res):
    """The thesis' friction dampers on the velocity relative to the container, stiff against the slow
    column: the top moves with the floor (ratio 1) at every frequency, the page's reading."""
    locked = next(a for a in res["alternatives"] if "against the container" in a["label"])
    np.testing.assert_allclose(locked["ratios"], 1.0, atol=0.02)
