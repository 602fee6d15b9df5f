"""The residual test's nuisance fit (core/faults/residuals.py): the bounded two-coefficient fit is
the exact minimum over its box, a constant model error is fitted as one, and a model error that
changes within the window (a payload taken on) is explained where a constant one is not."""

import math
import random

import pytest

from quadftc_ros.core.faults import residuals as R

LO, HI = -0.3 / 1.3, 0.3 / 0.7  # the bounds at model_error 0.3


def window_row(samples, dt=0.001, window=0.05):
    """A residual row's window sums, as glr_statistics accumulates them, of (psi, e) samples in time
    order (whitening 1)."""
    row = [0.0] * 11
    lw = math.exp(-dt / window)
    rho = math.exp(-dt / (R.CHANGE_TIME * window))
    for psi, e in samples:
        row[R.NU_A] = lw * row[R.NU_A] + psi * psi
        row[R.NU_AZ] = lw * rho * row[R.NU_AZ] + psi * psi
        row[R.NU_ZZ] = lw * rho * rho * row[R.NU_ZZ] + psi * psi
        row[R.NU_C] = lw * row[R.NU_C] + psi * e
        row[R.NU_CZ] = lw * rho * row[R.NU_CZ] + psi * e
        row[R.EE] = lw * row[R.EE] + e * e
    return row


def objective(row, u, v):
    goo = row[R.NU_A] - 2.0 * row[R.NU_AZ] + row[R.NU_ZZ]
    gon, gnn = row[R.NU_AZ] - row[R.NU_ZZ], row[R.NU_ZZ]
    co, cn = row[R.NU_C] - row[R.NU_CZ], row[R.NU_CZ]
    return u * u * goo + 2.0 * u * v * gon + v * v * gnn - 2.0 * (u * co + v * cn)


@pytest.mark.parametrize("seed", range(40))
def test_the_bounded_fit_is_the_minimum_over_its_box(seed):
    """Against a 201 x 201 grid of the box and a local search around the grid's best point: no
    point of the box does better than the fit, which lies in the box."""
    rng = random.Random(seed)
    samples = [(rng.gauss(0.0, 1.0), rng.gauss(0.0, 1.0) * rng.choice([0.1, 1.0, 10.0])) for _ in range(120)]
    row = window_row(samples)
    co, cn = row[R.NU_C] - row[R.NU_CZ], row[R.NU_CZ]
    u, v = R._nuisance(R._gram(row), co, cn, LO, HI)
    assert LO <= u <= HI and LO <= v <= HI
    q = objective(row, u, v)
    grid = [LO + (HI - LO) * k / 200 for k in range(201)]
    best = min((objective(row, a, b), a, b) for a in grid for b in grid)
    assert q <= best[0] + 1e-12 * abs(best[0]) + 1e-15
    for da in (-1e-4, 0.0, 1e-4):  # and nothing in the box near the fit is better
        for db in (-1e-4, 0.0, 1e-4):
            a, b = min(max(u + da, LO), HI), min(max(v + db, LO), HI)
            assert q <= objective(row, a, b) + 1e-12


def test_a_constant_model_error_is_fitted_as_one_and_explains_the_whole_residual():
    rng = random.Random(1)
    c = 0.2  # an inertia 1 / 1.2 of the model's
    samples = [(p, c * p) for p in (rng.gauss(0.0, 1.0) for _ in range(200))]
    row = window_row(samples)
    u, v = R._nuisance(R._gram(row), row[R.NU_C] - row[R.NU_CZ], row[R.NU_CZ], LO, HI)
    assert u == pytest.approx(c, rel=1e-9) and v == pytest.approx(c, rel=1e-9)
    assert R._misfit(row, R._gram(row), 0.0, 0.0, 0.0, 0.0, 0.0, LO, HI) == pytest.approx(0.0, abs=1e-9 * row[R.EE])


def test_a_model_error_that_changed_within_the_window_is_explained_better_than_by_a_constant():
    """A payload at the bound taken on 20 ms ago (coefficient 0 -> hi): the two coefficients
    recover the newer value's sign and leave a fraction of the misfit a constant fit leaves."""
    rng = random.Random(2)
    psis = [rng.gauss(0.0, 1.0) for _ in range(200)]
    samples = [(p, (HI if k >= 180 else 0.0) * p) for k, p in enumerate(psis)]
    row = window_row(samples)
    u, v = R._nuisance(R._gram(row), row[R.NU_C] - row[R.NU_CZ], row[R.NU_CZ], LO, HI)
    assert abs(u) < 0.5 * HI < v
    constant = min(
        row[R.EE] - 2.0 * t * row[R.NU_C] + t * t * row[R.NU_A]
        for t in (LO + (HI - LO) * k / 1000 for k in range(1001))
    )
    assert R._misfit(row, R._gram(row), 0.0, 0.0, 0.0, 0.0, 0.0, LO, HI) < 0.5 * constant
