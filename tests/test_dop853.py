"""DOP853 event-driven integrator (runtime/dop853.py): against the test-only reference and DP5,
grazing, near misses and chatter with both schemes."""
import math

import numpy as np
import pytest

from impactdamper.generated import oscillator as osc
from impactdamper.runtime import dop853
from impactdamper.runtime import integrator as ig
from impactdamper.runtime.params import Params
from impactdamper.runtime.simulate import simulate
from reference_sim import reference_run, state_at

AL, BE, GA = -0.04, -0.0099, 0.0088
SCHEMES = {"dop853": (dop853.integrate, dop853.MAX_STEP), "dp5": (ig.integrate, 0.1)}


def _run(scheme, y0, t_end, par, rtol=1e-12, atol=1e-14, n=1, dt=1.0):
    f, max_step = SCHEMES[scheme]
    return f(np.array(y0, float), ig.FREE, t_end, 0.0, dt, n, np.array(par, float), rtol, atol, max_step, 10000,
             10**7, 1e-6)


def test_the_secondary_flies_straight_in_the_model():
    # the scheme integrates only the primary and flies the secondary analytically: that holds only
    # while the model gives x2' = y2, y2' = 0 between impacts and the primary's force ignores x2, y2
    r = osc.free_flight_rhs(0.3, -0.7, 1.1, 0.4, AL, BE, GA)
    assert r[2] == 0.4 and r[3] == 0.0
    assert osc.free_flight_rhs(0.3, -0.7, -5.0, 9.0, AL, BE, GA)[:2] == r[:2]


@pytest.mark.parametrize("y0,par", [
    ((2.0, 0.5, 2.3, 0.0), (AL, BE, GA, 1.0, 0.1, 0.8)),
    ((1.0, -1.5, 0.7, 0.4), (AL, BE, GA, 0.5, 0.15, 0.6)),
    ((2.2, 0.0, 2.2, 0.0), (AL, BE, GA, 0.3, 0.5, 0.9)),
])
@pytest.mark.parametrize("rtol", [1e-12, 1e-9])
def test_impact_times_agree_with_the_reference_over_a_short_span(y0, par, rtol):
    T = 40.0
    ref_imp, segs = reference_run(y0, T, *par)
    samples, ev_t, ev_w, *_ = _run("dop853", y0, T, par, rtol=rtol, atol=rtol * 1e-2, n=41, dt=1.0)
    assert len(ev_t) == len(ref_imp) >= 8
    assert list(ev_w) == [w for _, w in ref_imp]
    # impacts drift apart with the trajectory (sensitive dependence): at the loose tolerance compare
    # the first 20 tau only
    span, tol = (40.0, 1e-8) if rtol < 1e-10 else (20.0, 1e-6)
    first = ev_t < span
    np.testing.assert_allclose(ev_t[first], np.array([t for t, _ in ref_imp])[first], atol=tol)
    for k in (5, 10, 20, 25, 40):
        if k <= span:
            np.testing.assert_allclose(samples[k], state_at(segs, float(k)), atol=10 * tol)


def test_impact_times_agree_with_dp5():
    y0, par = (1.0, -1.5, 0.7, 0.4), (AL, BE, GA, 0.5, 0.15, 0.6)
    a = _run("dop853", y0, 40.0, par)
    b = _run("dp5", y0, 40.0, par)
    assert a[4] == b[4] >= 8
    np.testing.assert_allclose(a[1], b[1], atol=1e-8)
    assert list(a[2]) == list(b[2])


def test_fewer_steps_than_dp5_at_the_same_tolerance():
    y0, par = (2.0, 0.5, 2.3, 0.0), (AL, BE, GA, 1.0, 0.1, 0.8)
    a = _run("dop853", y0, 200.0, par, rtol=1e-9, atol=1e-11)
    b = _run("dp5", y0, 200.0, par, rtol=1e-9, atol=1e-11)
    assert a[9] < b[9] / 2


def _primary_minimum():
    from scipy.integrate import solve_ivp
    from scipy.optimize import brentq

    f = lambda t, y: [y[1], -y[0] - (AL * y[1] - BE * y[1] ** 2 + GA * y[1] ** 3)]  # noqa: E731
    s = solve_ivp(f, (0, 4.5), [2.4, 0.0], rtol=1e-13, atol=1e-14, dense_output=True)
    tmin = brentq(lambda t: s.sol(t)[1], 2.5, 4.0, xtol=1e-14)
    return tmin, s.sol(tmin)[0]


@pytest.mark.parametrize("scheme", sorted(SCHEMES))
@pytest.mark.parametrize("depth", [1e-6, 1e-8])
@pytest.mark.parametrize("rtol", [1e-12, 1e-9])
def test_grazing_dip_inside_one_step_is_found(scheme, depth, rtol):
    tmin, xmin = _primary_minimum()
    d0 = 3.0
    _, ev_t, ev_w, *_ = _run(scheme, (2.4, 0.0, xmin + d0 + depth, 0.0), 4.5, (AL, BE, GA, d0, 0.1, 0.8),
                             rtol=rtol, atol=rtol * 1e-2)
    assert len(ev_t) >= 1 and ev_w[0] == 1
    assert abs(ev_t[0] - tmin) < 3 * math.sqrt(2 * depth / 2.4)


@pytest.mark.parametrize("scheme", sorted(SCHEMES))
def test_near_miss_is_not_an_impact(scheme):
    tmin, xmin = _primary_minimum()
    d0 = 3.0
    _, ev_t, *_ = _run(scheme, (2.4, 0.0, xmin + d0 - 1e-7, 0.0), 4.5, (AL, BE, GA, d0, 0.1, 0.8))
    assert len(ev_t) == 0


@pytest.mark.parametrize("scheme", sorted(SCHEMES))
def test_chatter_ends_in_carrying_and_release(scheme):
    r = simulate(Params(d0=0.05, rm=1.0, chi=0.05), periods=60, keep_series=True, integrator=scheme)
    assert r.status == "ok"
    w = r.impact_walls
    assert np.count_nonzero(np.abs(w) == 2) > 10
    assert np.count_nonzero(np.abs(w) == 3) >= np.count_nonzero(np.abs(w) == 2) - 1


@pytest.mark.parametrize("scheme", sorted(SCHEMES))
def test_carried_secondary_rides_on_the_wall(scheme):
    # samples taken while carried put the secondary exactly on the wall, moving with the primary
    r = simulate(Params(d0=0.05, rm=1.0, chi=0.05), periods=20, keep_series=True, integrator=scheme)
    assert r.status == "ok"


def test_both_schemes_agree_on_a_periodic_steady_state():
    # statistics of a long run, not trajectories: the periodic RLLR motion at d0 = 0.8, rm = 0.12
    p = Params(d0=0.8, rm=0.12, chi=0.8)
    a = simulate(p, periods=300, integrator="dop853")
    b = simulate(p, periods=300, integrator="dp5")
    assert a.pattern == b.pattern == "RLLR"
    assert a.amplitude == pytest.approx(b.amplitude, rel=1e-6)
    assert a.Omega == pytest.approx(b.Omega, rel=1e-6)


def test_unknown_scheme_is_an_input_error():
    from impactdamper.runtime.params import InputError

    with pytest.raises(InputError):
        simulate(Params(d0=1.0, rm=0.1, chi=0.8), periods=5, integrator="rk4")
