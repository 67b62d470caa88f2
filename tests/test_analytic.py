"""The two-impact periodic solution (section 5.2) against the full system and the paper."""
import math

import numpy as np
import pytest
import sympy as sp
from scipy.optimize import root

from impactdamper.derivation import periodic
from impactdamper.runtime.analytic import continue_in_d0, limit_cycle, solve
from impactdamper.runtime.params import Params


@pytest.fixture(scope="module")
def full_system():
    eqs = periodic.full_system()
    f = sp.lambdify(list(periodic.UNKNOWNS) + list(periodic.PARAMS), list(eqs.values()), "math")
    return f


@pytest.mark.parametrize("d0,rm,chi", [(1.6, 0.08, 0.8), (1.0, 0.12, 0.7), (0.8, 0.1, 0.8)])
def test_reduced_root_solves_full_11_equation_system(d0, rm, chi, full_system):
    sol = solve(d0, rm, chi)
    assert sol.ok, sol.problems
    par = Params(d0=d0, rm=rm, chi=chi).kernel_args
    z = np.array([sol.c1, sol.d1, sol.c2, sol.d2, sol.rho1, sol.rho2, sol.v1, sol.v2, sol.Omega, sol.tau1, sol.a])
    assert np.max(np.abs(full_system(*z, *par))) < 1e-8
    # independently: a generic root finder on all 11 unknowns from a perturbed start
    start = z * (1 + 0.01 * np.random.default_rng(1).standard_normal(11))
    r = root(lambda u: full_system(*u, *par), start, method="lm", options={"xtol": 1e-14, "ftol": 1e-14})
    assert np.max(np.abs(full_system(*r.x, *par))) < 1e-9
    np.testing.assert_allclose(r.x, z, rtol=1e-6, atol=1e-8)


def test_omega_near_paper_at_d0_1p6():
    sol = solve(1.6, 0.08, 0.8)
    assert sol.ok
    assert sol.Omega == pytest.approx(0.9484, rel=0.005)  # paper, section 6


GRID_D0 = np.round(np.arange(0.5, 2.21, 0.1), 3)


@pytest.fixture(scope="module")
def grid():
    return {(chi, rm): continue_in_d0(GRID_D0, rm, chi) for chi in (0.8, 0.7) for rm in (0.08, 0.10, 0.12, 0.15)}


def _upper(sols):
    A1 = limit_cycle()["A1"]
    return [s for s in sols if s.ok and s.a > 0.5 * A1]


def test_asymmetry_small_over_grid(grid):
    # paper: |tau1 - pi/Omega| < about 0.1 for the data used
    ups = [s for sols in grid.values() for s in _upper(sols)]
    assert len(ups) > 40
    assert max(abs(s.tau1 - math.pi / s.Omega) for s in ups) < 0.1


def test_amplitude_falls_with_d0(grid):
    for key, sols in grid.items():
        up = _upper(sols)
        amps = [s.Ac_over_Au for s in up]
        assert len(amps) >= 2, key  # the two-impact range narrows with rm, falling chi
        assert all(b < a for a, b in zip(amps, amps[1:])), key


def test_amplitude_falls_with_rm_and_with_falling_chi():
    at = lambda rm, chi: solve(1.0, rm, chi)  # noqa: E731
    rms = [at(rm, 0.8) for rm in (0.08, 0.10, 0.12, 0.15)]
    assert all(s.ok for s in rms)
    assert all(b.Ac_over_Au < a.Ac_over_Au for a, b in zip(rms, rms[1:]))
    chis = [solve(0.7, 0.08, chi) for chi in (0.8, 0.7, 0.6)]
    assert all(s.ok for s in chis)
    assert all(b.Ac_over_Au < a.Ac_over_Au for a, b in zip(chis, chis[1:]))


def test_invalid_or_failed_solutions_are_flagged():
    sol = solve(1.0, 0.0, 0.8)  # no damper
    assert not sol.ok and sol.problems
    far = solve(20.0, 0.08, 0.8)  # clearance far beyond any two-impact motion
    assert not far.ok and far.problems
