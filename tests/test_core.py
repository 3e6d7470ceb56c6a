"""Time-domain core against independent references (issue: shaker simulator).

Exact references kept at module level (``exact_*``): fixed-free chain frequencies,
the complex frequency response of a damped chain (a dense solve written here).
"""

import itertools
import math
import os

import numpy as np
import pytest


from sim.integrate import Simulation, simulate
from sim.scene.load import scene_from_dict


def exact_chain_omegas(s, m, n, count=3):
    """w_j = 2 sqrt(s/m) sin((2j-1) pi / (2(2n+1))), fixed-free uniform chain."""
    j = np.arange(1, count + 1)
    return 2.0 * math.sqrt(s / m) * np.sin((2 * j - 1) * math.pi / (2 * (2 * n + 1)))


def exact_floor_response(mass, stiff, coef, omega, relative=False):
    """Complex layer amplitudes per unit floor amplitude, dense solve (independent of the package)."""
    n = mass.size
    kmat = np.zeros((n, n), complex)
    for i in range(n):  # spring i below layer i; spring n-1 on the floor
        ks = stiff[i] + (1j * omega * coef[i] if relative else 0.0)
        kmat[i, i] += ks
        if i + 1 < n:
            kmat[i + 1, i + 1] += ks
            kmat[i, i + 1] -= ks
            kmat[i + 1, i] -= ks
    a = kmat - omega**2 * np.diag(mass) + (0.0 if relative else 1j * omega * np.diag(coef))
    rhs = np.zeros(n, complex)
    rhs[-1] = stiff[-1] + (1j * omega * coef[-1] if relative else 0.0)
    return np.linalg.solve(a, rhs)


def chain_scene(n=10, mass=1.0, stiffness=1e4, **sections):
    d = {"chain": {"mass": mass, "stiffness": stiffness, "count": n}, "model": {"gravity": False},
         "run": {"duration": 1.0}}
    for k, v in sections.items():
        d.setdefault(k, {}).update(v)
    return scene_from_dict(d)


def test_free_vibration_matches_exact_chain_frequencies():
    n, s, m = 8, 1e4, 1.0
    w = exact_chain_omegas(s, m, n)
    # start in a mix of the first three modes; frequencies from the top-layer history (FFT peak + refinement)
    from scipy.linalg import eigh

    k = np.diag(np.r_[s, np.full(n - 1, 2 * s)]) + np.diag(np.full(n - 1, -s), 1) + np.diag(np.full(n - 1, -s), -1)
    _, phi = eigh(k, np.eye(n) * m)
    x0 = 1e-3 * (phi[:, 0] + phi[:, 1] + phi[:, 2])
    duration = 60.0
    sc = chain_scene(n, m, s, run={"duration": duration, "dt": 2e-4, "record_interval": 2e-3})
    sim, out = simulate(sc, x0=x0)
    u = out["top_displacement"]
    t = out["time"]
    found = []
    for wj in w:
        # project on each frequency by a least-squares fit of the three exact-mode sinusoids' neighbourhood
        grid = np.linspace(wj * 0.995, wj * 1.005, 2001)
        win = np.hanning(t.size)
        power = [abs(np.sum(win * u * np.exp(-1j * g * t))) for g in grid]
        found.append(grid[int(np.argmax(power))])
    err = np.abs(np.array(found) - w) / w
    assert np.all(err < 1e-3), err


@pytest.mark.parametrize("relative", [False, True])
def test_damped_floor_response_within_half_percent(relative):
    n, f = 6, 12.0
    omega = 2 * math.pi * f
    sc = chain_scene(n, 1.0, 1e4, model={"damping": "viscous", "damping_coefficient": 50.0,
                                         "damping_reference": "relative" if relative else "absolute"},
                     excitation={"type": "sine", "frequency": f, "amplitude": 1e-3},
                     run={"duration": 8.0, "record_interval": 1e-4, "dt": 1e-4},
                     )
    sc.data["run"]["record"] = ["displacement"]
    sim, out = simulate(sc)
    x = out["displacement"]
    t = out["time"]
    last = t > t[-1] - 1.0 / f * 5  # five periods of steady state
    ref = np.abs(exact_floor_response(np.ones(n), np.full(n, 1e4), np.full(n, 50.0), omega, relative)) * 1e-3
    amp = (x[last].max(axis=0) - x[last].min(axis=0)) / 2
    assert np.all(np.abs(amp - ref) / ref < 5e-3), (amp, ref)


def test_energy_balance_damped_run_at_auto_dt():
    sc = scene_from_dict({
        "bin": {"height": 0.292, "diameter": 0.15},
        "material": {"particle_density": 1439.0, "bulk_density": 798.0, "unit_area_rigidity": 6.63e5},
        "layers": {"count": 60},
        "excitation": {"type": "sine", "frequency": 30.0, "amplitude": 0.2e-3},
        "model": {"damping": "viscous", "damping_ratio": 0.05},
        "run": {"duration": 2.0},
    })
    sim, out = simulate(sc)
    w = out["work_input"]
    e = out["energy_kinetic"] + out["energy_elastic"] + out["energy_dissipated"]
    assert w[-1] > 0
    assert np.max(np.abs(w - e)) < 1e-4 * w[-1]


def _combos():
    contacts = ["linear", "unilateral"]
    dampers = [
        {"damping": "none"},
        {"damping": "viscous", "damping_ratio": 0.05},
        {"damping": "viscous", "damping_ratio": 0.05, "damping_reference": "relative"},
        {"damping": "modal", "damping_ratio": 0.05},
        {"damping": "friction"},
        {"damping": "friction", "damping_reference": "relative"},
        {"damping": "friction", "friction_form": "appendix-a", "transient_damping": 0.3},
        {"damping": "coulomb"},
        {"damping": "coulomb", "damping_reference": "relative"},
    ]
    cons = [{"consolidation": "none"}, {"consolidation": "wedge-in", "closure_cap": "column"},
            {"consolidation": "wedge-in", "relaxation_time": 0.05}]
    # a covering array of strength 2 over what shapes the compiled kernel (every pair of a contact, a
    # damper and a law runs at least once): each damper runs once without a law on one contact and
    # once with the wedge-in law on the other, and the wedge-in runs alternate its two run-time options
    # (the column's cap, a relaxation time; Params, not the variant) so that each meets both contacts.
    # Each kernel path compiles a variant of its own: 18 variants (the full product's 54 runs were most
    # of the suite's compile time)
    combos = [(contacts[d % 2], d, 0) for d in range(len(dampers))]
    combos += [(contacts[(d + 1) % 2], d, 1 + (d // 2) % 2) for d in range(len(dampers))]
    return combos, dampers, cons


_COMBOS, _DAMPERS, _CONS = _combos()


@pytest.mark.parametrize("contact,di,ci", _COMBOS)
def test_kernel_matches_numpy_reference(contact, di, ci):
    model = {"contact": contact, **_DAMPERS[di], **_CONS[ci]}
    sc = scene_from_dict({
        "bin": {"height": 0.05, "diameter": 0.15},
        "material": {"particle_density": 1439.0, "bulk_density": 798.0, "unit_area_rigidity": 6.63e5,
                     "friction_angle": 25.0},
        "layers": {"count": 8},
        "excitation": {"type": "sine", "frequency": 30.0, "amplitude": 0.5e-3, "ramp_time": 0.02,
                       # Appendix A's quadrature friction is defined with the top prescribed
                       "applied_at": "top" if model.get("friction_form") == "appendix-a" else "floor"},
        "model": model,
        "run": {"duration": 1.0, "record_interval": 1e-3,
                "record": ["displacement", "velocity", "contact_force"]
                + (["consolidation", "structure_angle"] if ci else [])},
    })
    # 1e4 steps; the relative Coulomb oracle is a Python Gauss-Seidel loop, so 2e3 there
    steps = 2_000 if (_DAMPERS[di].get("damping") == "coulomb" and "damping_reference" in _DAMPERS[di]) else 10_000
    a_sim, a = simulate(sc, n_steps=steps, backend="numba")
    b_sim, b = simulate(sc, n_steps=steps, backend="numpy")
    for name in ["displacement", "velocity", "work_input", "energy_dissipated", "settlement"]:
        scale = np.max(np.abs(b[name])) + 1e-300
        assert np.max(np.abs(a[name] - b[name])) <= 1e-12 * scale, name
    scale = np.max(np.abs(b_sim.state.x)) + 1e-300
    assert np.max(np.abs(a_sim.state.x - b_sim.state.x)) <= 1e-11 * scale


def test_user_dt_above_limit_is_refused():
    from sim.errors import SceneError

    sc = chain_scene(4, 1.0, 1e4, run={"dt": 0.05})
    with pytest.raises(SceneError, match="stability limit"):
        Simulation(sc)


def test_auto_dt_stable_on_stiffness_varying_by_1e6():
    n = 20
    stiff = [1e2 if i % 2 else 1e8 for i in range(n)]
    sc = scene_from_dict({"chain": {"mass": [1.0] * n, "stiffness": stiff}, "model": {"gravity": False},
                          "excitation": {"type": "sine", "frequency": 5.0, "amplitude": 1e-3},
                          "run": {"duration": 0.5}})
    sim, out = simulate(sc)
    assert np.all(np.isfinite(out["top_displacement"]))
    w = out["work_input"]
    e = out["energy_kinetic"] + out["energy_elastic"] + out["energy_dissipated"]
    assert np.max(np.abs(w - e)) <= 1e-6 * np.max(np.abs(w)) + 1e-12


def test_unstable_dt_is_reported_as_numerical_failure():
    from sim.errors import NumericalError

    sc = chain_scene(4, 1.0, 1e4, run={"dt": 0.03, "duration": 20.0})
    sim = Simulation(sc, allow_unstable=True)
    sim.set_initial(np.full(4, 1e-3))
    with pytest.raises(NumericalError, match="unstable"):
        sim.advance(sim.n_steps, sim.make_recorder(4096))


def _wheat(model, amp, freq=30.0):
    return scene_from_dict({
        "bin": {"height": 0.1, "diameter": 0.15},
        "material": {"particle_density": 1439.0, "bulk_density": 798.0, "unit_area_rigidity": 6.63e5},
        "layers": {"count": 20},
        "excitation": {"type": "sine", "frequency": freq, "amplitude": amp},
        "model": {"damping": "viscous", "damping_ratio": 0.05, **model},
        "run": {"duration": 1.0, "record": ["contact_force", "displacement"]},
    })


def test_unilateral_equals_linear_when_no_spring_goes_into_tension():
    amp = 2e-5  # 0.07 g at 30 Hz: far from lift-off
    _, lin = simulate(_wheat({"contact": "linear"}, amp))
    _, uni = simulate(_wheat({"contact": "unilateral"}, amp))
    assert lin["contact_force"].min() > 0
    scale = np.max(np.abs(lin["displacement"]))
    assert np.max(np.abs(lin["displacement"] - uni["displacement"])) <= 1e-9 * scale


def test_unilateral_lift_off_at_3g():
    f = 30.0
    amp = 3 * 9.81 / (2 * math.pi * f) ** 2
    _, out = simulate(_wheat({"contact": "unilateral"}, amp))
    fc = out["contact_force"]
    assert fc.min() >= 0.0
    lost = fc[:, 0] == 0.0
    assert lost.any(), "the top layer never lost contact at 3 g"
    # it lands again: contact force positive after a flight
    first = np.argmax(lost)
    assert (fc[first:, 0] > 0).any()


def test_second_order_convergence_of_the_steady_amplitude():
    """Halving dt divides the steady-amplitude error by 4 (central difference, implicit damping)."""
    n, f = 6, 12.0
    omega = 2 * math.pi * f
    ref = exact_floor_response(np.ones(n), np.full(n, 1e4), np.full(n, 50.0), omega) * 1e-3
    errs = []
    for dt in (1e-3, 5e-4):
        sc = chain_scene(n, 1.0, 1e4, model={"damping": "viscous", "damping_coefficient": 50.0},
                         excitation={"type": "sine", "frequency": f, "amplitude": 1e-3},
                         run={"duration": 8.0, "record_interval": dt, "dt": dt})
        sc.data["run"]["record"] = ["displacement"]
        _, out = simulate(sc)
        t = out["time"]
        sel = t >= t[-1] - 10 / f
        basis = np.column_stack([np.sin(omega * t[sel]), np.cos(omega * t[sel]), np.ones(sel.sum())])
        coef, *_ = np.linalg.lstsq(basis, out["displacement"][sel], rcond=None)
        errs.append(np.max(np.abs(coef[0] + 1j * coef[1] - ref)) / np.max(np.abs(ref)))
    order = math.log2(errs[0] / errs[1])
    assert 1.8 < order < 2.2, (errs, order)


def test_thin_unilateral_layers_stay_stable_at_auto_dt():
    """1000 layers of 0.29 mm at 1.6 g: impacts resolved by run.contact_steps (was unstable at 3 steps)."""
    from sim.scene import load_scene

    sc = load_scene("wheat-model-bin-thesis", ["layers.count=1000", 'model.damping="none"', 'model.consolidation="none"',
                                        "run.duration=20", "run.record_interval=0.01"])
    sim, out = simulate(sc)
    assert sim.dt <= math.pi / (2.0 / sim.dt_limit) / 8 * (1 + 1e-12)
    e = out["energy_kinetic"] + out["energy_elastic"]
    assert np.all(np.isfinite(e)) and np.max(e) <= 1.1 * np.max(out["work_input"])


# ---------------------------------------------------------------------------------------
# the compiled cache is keyed on every compiled source (STYLE.md 20)

#: a kernel in one file that inlines a helper of another (as sim.core.kernel inlines
#: sim.core.friction.coefficient); written into a copied package tree only
PROBE = '''
from sim.core.friction import coefficient
from sim.core.jit import jit


@jit()
def probe(omega):
    return coefficient(0, 1.0, 1.0, 1e9, 1e-3, omega)
'''

PROBE_RUN = '''
import sys
import sim
from sim.core import _probe
from sim.core.jit import is_ready
assert sim.__file__.startswith(sys.argv[1]), sim.__file__
ready = is_ready(_probe.probe)
print(repr((_probe.probe(100.0), ready)))
'''


def exact_coefficient(capacity, omega, amplitude):
    """Eq. 4-3 below the cap: c = 4 C / (pi w X)."""
    return 4.0 * capacity / (math.pi * omega * amplitude)


@pytest.fixture
def package_copy(tmp_path):
    """A copy of the package (plus a probe kernel) importable from ``tmp_path / "src"``."""
    import shutil

    import sim

    src = tmp_path / "src"
    shutil.copytree(os.path.dirname(sim.__file__), src / "sim",
                    ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
    (src / "sim" / "core" / "_probe.py").write_text(PROBE)
    return src


def _run_probe(src, cache):
    import subprocess
    import sys

    env = {**os.environ, "PYTHONPATH": str(src), "NUMBA_CACHE_DIR": str(cache)}
    env.pop("NUMBA_DISABLE_JIT", None)
    out = subprocess.run([sys.executable, "-c", PROBE_RUN, str(src)], env=env, capture_output=True, text=True,
                         cwd=src, timeout=600)
    assert out.returncode == 0, out.stderr
    return eval(out.stdout.strip())


def test_cached_kernel_follows_an_edit_of_an_inlined_helper(package_copy, tmp_path):
    """Halving what friction.coefficient returns halves the next run's result, although the
    kernel's own file is unchanged (numba alone served the stale cached code: issue 19.13)."""
    cache = tmp_path / "numba-cache"
    first, ready = _run_probe(package_copy, cache)
    assert first == pytest.approx(exact_coefficient(1.0, 100.0, 1e-3), rel=1e-12) and not ready
    again, ready = _run_probe(package_copy, cache)
    assert again == first and ready  # served from the disk cache
    friction = package_copy / "sim" / "core" / "friction.py"
    text = friction.read_text()
    assert text.count("return c if c < cap else cap") == 1
    friction.write_text(text.replace("return c if c < cap else cap", "return 0.5 * (c if c < cap else cap)"))
    edited, ready = _run_probe(package_copy, cache)
    assert not ready  # the index is stale: it compiles
    assert edited == pytest.approx(0.5 * first, rel=1e-12)


def test_source_key_covers_every_compiled_file(package_copy):
    """The key changes with any file of sim/core and with a compiled module elsewhere, not with others."""
    from sim.core.jit import compiled_sources, source_key

    pkg = package_copy / "sim"
    names = {p.relative_to(pkg).as_posix() for p in compiled_sources(pkg)}
    assert {"core/kernel.py", "core/friction.py", "core/state.py", "core/rk.py", "core/_probe.py"} <= names
    assert "runner.py" not in names and "model/chain.py" not in names
    key = source_key(pkg)
    state = pkg / "core" / "state.py"
    state.write_text(state.read_text() + "\n# an edit\n")
    source_key.cache_clear()
    key_core = source_key(pkg)
    assert key_core != key
    (pkg / "model" / "jitted.py").write_text("from sim.core.jit import jit\n")
    source_key.cache_clear()
    assert source_key(pkg) != key_core
    runner = pkg / "runner.py"
    before = source_key(pkg)
    runner.write_text(runner.read_text() + "\n# not compiled\n")
    source_key.cache_clear()
    assert source_key(pkg) == before
    source_key.cache_clear()
