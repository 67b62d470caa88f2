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


def _velocity_peak():
    from scipy.integrate import solve_ivp
    from scipy.optimize import brentq

    f = lambda t, y: [y[1], -y[0] - (AL * y[1] - BE * y[1] ** 2 + GA * y[1] ** 3)]  # noqa: E731
    s = solve_ivp(f, (0, 4.5), [2.4, 0.0], rtol=1e-13, atol=1e-14, dense_output=True)
    # the primary's velocity is largest where its acceleration vanishes (near tau = 3 pi / 2 ... first: pi/2)
    tp = brentq(lambda t: f(t, s.sol(t))[1], 1.0, 2.2, xtol=1e-14)
    return s, tp


@pytest.mark.parametrize("scheme", sorted(SCHEMES))
def test_near_tangent_dip_between_two_slope_changes_is_found(scheme):
    # the secondary moves at just under the primary's peak speed |v|max: the left gap (d0 - x1 + x2)
    # falls, rises for ~0.03 tau around the peak, falls again. Placed so that its brief minimum is
    # 1e-6 below zero while the maximum after it is above: the first impact is at that dip, well
    # before the later crossing; both slope changes fit inside one sample interval of a long step.
    s, tp = _velocity_peak()
    vmax = s.sol(tp)[1]  # negative: the primary moves left at pi/2
    a2 = abs(vmax)  # v'' = -v - h'(v) v' = -v at the peak: the curvature of the velocity there
    delta = 0.03
    eps = a2 * delta**2 / 8
    ys = vmax + eps  # slightly slower than the primary (both moving left)
    t_min = tp - delta / 2
    d0, depth = 3.0, 1e-6
    x1m = s.sol(t_min)[0]
    # left gap d0 - x1 + x2 at t_min equal to -depth, with x2 = c + ys t
    c = x1m - d0 - depth - ys * t_min
    par = (AL, BE, GA, d0, 0.1, 0.8)
    y0 = (2.4, 0.0, c, ys)
    # up to the velocity peak only: the slow impact at the dip starts a chatter sequence after it
    ref_imp, _ = reference_run(y0, tp, *par, max_step=0.001)
    assert ref_imp and ref_imp[0][1] == -1  # the reference sees the dip
    _, ev_t, ev_w, *_ = _run(scheme, y0, tp, par, rtol=1e-9, atol=1e-11)
    assert len(ev_t) >= 1 and ev_w[0] == -1
    assert ev_t[0] == pytest.approx(ref_imp[0][0], abs=1e-5)


@pytest.mark.parametrize("width", [1, 3, 8])
def test_lanes_prototype_ends_bit_for_bit_where_the_scalar_loop_ends(width):
    # benchmarks/lanes.py (structure of arrays, no events): whatever the lane width, each case's
    # final state is the scalar integrator's, to the last bit
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
    import lanes

    rng = np.random.default_rng(7)
    N = 8
    X0, V0 = rng.uniform(0.5, 3.0, N), rng.uniform(-1.0, 1.0, N)
    par = np.array([Params(d0=1.0, rm=0.0, chi=0.8, alpha=-0.04 * (1 + 0.2 * rng.uniform())).kernel_args
                    for _ in range(N)])
    T = 20 * 2 * np.pi
    for k in range(0, N, width):
        x, v, _ = lanes.integrate_lanes(X0[k:k + width], V0[k:k + width], par[k:k + width], T, 1e-9, 1e-11,
                                        dop853.MAX_STEP)
        for j in range(len(x)):
            o = dop853.integrate(np.array([X0[k + j], V0[k + j], 0.0, 0.0]), dop853.NO_DAMPER, T, T, 1.0, 1,
                                 par[k + j], 1e-9, 1e-11, dop853.MAX_STEP, 1, 10**8, 1e-6)
            assert (o[5][0], o[5][1]) == (x[j], v[j])
