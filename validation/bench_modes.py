"""Cost and error of inverse superposition (Sec. 6.3) against LAPACK, uniform chains n = 10 ... 2000.

Both compute the lowest 3 modes (as the thesis does); errors are the largest
relative frequency error against the exact lambda_j = 4 sin^2((2j-1) pi / (2(2n+1))).
Costs are measured in this run (best of 3, seconds of wall time).
"""

import time

import numpy as np

from sim.api import inverse_superposition, natural_modes

SIZES = (10, 20, 50, 100, 200, 500, 1000, 2000)


def _best(fn, repeat=3):
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def rows(sizes=SIZES, count=3):
    out = []
    for n in sizes:
        m, s = np.ones(n), np.ones(n)
        j = np.arange(1, count + 1)
        exact = np.sqrt(4 * np.sin((2 * j - 1) * np.pi / (2 * (2 * n + 1))) ** 2) / (2 * np.pi)
        err = lambda modes: float(np.max(np.abs(modes.frequencies - exact) / exact))  # noqa: E731
        t_l, lap = _best(lambda: natural_modes(m, s, count))
        t_t, thesis = _best(lambda: inverse_superposition(m, s, count))
        t_i, tight = _best(lambda: inverse_superposition(m, s, count, tol=1e-10, max_iter=10_000))
        out.append((n, t_l, err(lap), t_t, err(thesis), t_i, err(tight), int(tight.iterations.sum())))
    return out


def table(sizes=SIZES):
    head = ("| n | LAPACK s | LAPACK err | inv. sup. tol 0.005 s | err | inv. sup. tol 1e-10 s | err | "
            "solves | cost ratio (1e-10 / LAPACK) |\n|---|---|---|---|---|---|---|---|---|")
    lines = [head]
    for n, t_l, e_l, t_t, e_t, t_i, e_i, its in rows(sizes):
        lines.append(f"| {n} | {t_l:.2e} | {e_l:.1e} | {t_t:.2e} | {e_t:.1e} | {t_i:.2e} | {e_i:.1e} | {its} | "
                     f"{t_i / t_l:.1f} |")
    return "\n".join(lines)


if __name__ == "__main__":
    print(table())
