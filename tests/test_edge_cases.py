"""Numerical corner cases: each ends with a correct, labelled result; symmetry; reproducibility."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from impactdamper.cli.main import main
from impactdamper.runtime import integrator as ig
from impactdamper.runtime.analytic import limit_cycle, solve
from impactdamper.runtime.params import Params
from impactdamper.runtime.simulate import simulate


def test_clearance_larger_than_the_motion_means_no_impacts():
    # the secondary starts centred at rest; the primary's excursion (A1 = 2.46) is less than d0 = 10
    r = simulate(Params(d0=10.0, rm=0.1, chi=0.8), periods=200)
    assert r.status == "ok" and r.impacts_per_cycle == 0 and r.pattern == ""
    assert r.Ac_over_Au == pytest.approx(1.0, abs=0.01)  # the uncontrolled limit cycle
    s = solve(params=Params(d0=10.0, rm=0.1, chi=0.8))
    assert not s.ok and s.problems


def test_vanishing_mass_ratio_tends_to_the_uncontrolled_oscillator():
    r = simulate(Params(d0=1.0, rm=1e-9, chi=0.8), periods=300)
    A1 = limit_cycle(Params())["A1"]
    assert r.status == "ok" and r.amplitude == pytest.approx(A1, rel=2e-3)


def test_elastic_impacts_run_and_lose_no_energy_at_impacts():
    r = simulate(Params(d0=1.0, rm=0.1, chi=1.0), periods=200)
    assert r.status == "ok" and r.impacts_per_cycle > 0
    from impactdamper.generated.oscillator import impact_map

    q, w, rm = 0.7, -0.3, 0.1
    p1, p2 = impact_map(q, w, rm, 1.0)
    assert 0.5 * (p1**2 + rm * p2**2) == pytest.approx(0.5 * (q**2 + rm * w**2), rel=1e-14)


def test_very_small_restitution_ends_in_carrying_and_terminates():
    r = simulate(Params(d0=0.5, rm=0.1, chi=0.01), periods=100)
    assert r.status == "ok"  # no hang, no safety stop: chatter turns into carrying and release
    assert np.isfinite(r.amplitude)


@settings(max_examples=15, deadline=None)
@given(st.floats(-2.5, 2.5), st.floats(-2.5, 2.5), st.floats(-0.9, 0.9), st.floats(-1, 1))
def test_without_beta_the_motion_is_odd_symmetric(x1, y1, rel, y2):
    # beta = 0: the force is odd in velocity and the walls are symmetric, so -y0 gives -x(t) exactly
    par = np.array([-0.04, 0.0, 0.0088, 1.0, 0.1, 0.8])
    y0 = np.array([x1, y1, x1 + rel, y2])
    a = ig.integrate(y0, ig.FREE, 60.0, 0.0, 0.1, 600, par, 1e-10, 1e-12, 0.1, 10000, 10**7, 1e-6)
    b = ig.integrate(-y0, ig.FREE, 60.0, 0.0, 0.1, 600, par, 1e-10, 1e-12, 0.1, 10000, 10**7, 1e-6)
    np.testing.assert_allclose(a[0], -b[0], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(a[2], -b[2])  # right and left walls swap


def test_same_input_same_output_bit_for_bit(capsys):
    outs = []
    for _ in range(2):
        assert main(["simulate", "--d0", "1.6", "--rm", "0.08", "--chi", "0.8", "--periods", "100", "--json"]) == 0
        outs.append(capsys.readouterr().out)
    assert outs[0] == outs[1]
    a = simulate(Params(d0=0.4, rm=0.15, chi=0.8), periods=100, keep_series=True)
    b = simulate(Params(d0=0.4, rm=0.15, chi=0.8), periods=100, keep_series=True)
    assert a.x1.tobytes() == b.x1.tobytes() and a.Omega == b.Omega and math.isfinite(a.Omega)
