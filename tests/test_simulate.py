"""The event-driven simulator: against solve_ivp, event accuracy, impact law, chatter, the paper."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from impactdamper.generated import oscillator as osc
from impactdamper.runtime import integrator as ig
from impactdamper.runtime.params import PAPER_RIG, Params
from impactdamper.runtime.simulate import simulate
from reference_sim import reference_run, state_at

AL, BE, GA = -0.04, -0.0099, 0.0088


def _run(y0, t_end, par, rtol=1e-12, atol=1e-14, n=0, dt=1.0, t0=0.0):
    return ig.integrate(np.array(y0, float), ig.FREE, t_end, t0, dt, max(n, 1), np.array(par, float),
                        rtol, atol, 0.1, 10000, 10**7, 1e-6)


@pytest.mark.parametrize("y0,par", [
    ((2.0, 0.5, 2.3, 0.0), (AL, BE, GA, 1.0, 0.1, 0.8)),
    ((1.0, -1.5, 0.7, 0.4), (AL, BE, GA, 0.5, 0.15, 0.6)),
])
def test_agrees_with_solve_ivp_over_a_short_span(y0, par):
    T = 40.0
    ref_imp, segs = reference_run(y0, T, *par)
    samples, ev_t, ev_w, *_ = _run(y0, T, par, n=41, dt=1.0)
    n = min(len(ref_imp), len(ev_t))
    assert n >= 8
    np.testing.assert_allclose(ev_t[:n], [t for t, _ in ref_imp[:n]], atol=1e-8)
    assert list(ev_w[:n]) == [w for _, w in ref_imp[:n]]
    for k in (10, 25, 40):
        np.testing.assert_allclose(samples[k], state_at(segs, float(k)), atol=1e-7)


def _primary_minimum():
    # reference: uncontrolled motion from (2.4, 0) has its first minimum near tau = pi
    from scipy.integrate import solve_ivp
    from scipy.optimize import brentq

    f = lambda t, y: [y[1], -y[0] - (AL * y[1] - BE * y[1] ** 2 + GA * y[1] ** 3)]  # noqa: E731
    s = solve_ivp(f, (0, 4.5), [2.4, 0.0], rtol=1e-13, atol=1e-14, dense_output=True)
    tmin = brentq(lambda t: s.sol(t)[1], 2.5, 4.0, xtol=1e-14)
    return tmin, s.sol(tmin)[0]


@pytest.mark.parametrize("depth", [1e-6, 1e-8])
def test_grazing_dip_inside_one_step_is_found(depth):
    # the secondary rests where the right wall passes it by only `depth` at the primary's minimum;
    # the penetration lasts ~2 sqrt(2 depth / A) (< 3e-3), far shorter than a step
    tmin, xmin = _primary_minimum()
    d0 = 3.0
    c = xmin + d0 + depth
    _, ev_t, ev_w, *_ = _run((2.4, 0.0, c, 0.0), 4.5, (AL, BE, GA, d0, 0.1, 0.8), rtol=1e-12, atol=1e-14)
    assert len(ev_t) >= 1 and ev_w[0] == 1
    assert abs(ev_t[0] - tmin) < 3 * math.sqrt(2 * depth / 2.4)


def test_near_miss_is_not_an_impact():
    tmin, xmin = _primary_minimum()
    d0 = 3.0
    _, ev_t, *_ = _run((2.4, 0.0, xmin + d0 - 1e-7, 0.0), 4.5, (AL, BE, GA, d0, 0.1, 0.8))
    assert len(ev_t) == 0


@settings(max_examples=200, deadline=None)
@given(q=st.floats(-5, 5), w=st.floats(-5, 5), rm=st.floats(0.001, 2.0), chi=st.floats(0.001, 1.0))
def test_impact_map_conserves_momentum_and_never_creates_energy(q, w, rm, chi):
    p, s = osc.impact_map(q, w, rm, chi)
    assert p + rm * s == pytest.approx(q + rm * w, abs=1e-12)
    e_before = 0.5 * q * q + 0.5 * rm * w * w
    e_after = 0.5 * p * p + 0.5 * rm * s * s
    assert e_after <= e_before + 1e-12
    # energy lost = (1 - chi^2) * reduced mass * closing speed^2 / 2 (independent formula)
    assert e_before - e_after == pytest.approx(0.5 * (1 - chi**2) * rm / (1 + rm) * (q - w) ** 2, abs=1e-10)


def test_chatter_ends_in_carrying_and_release_without_hanging():
    r = simulate(Params(d0=0.05, rm=1.0, chi=0.05), periods=60, keep_series=True)
    assert r.status == "ok"
    w = r.impact_walls
    assert np.count_nonzero(np.abs(w) == 2) > 10  # carried phases began
    assert np.count_nonzero(np.abs(w) == 3) >= np.count_nonzero(np.abs(w) == 2) - 1  # and ended


def test_safety_limit_is_reported():
    r = simulate(Params(d0=0.05, rm=1.0, chi=0.05), periods=60, max_events=20)
    assert r.status.startswith("stopped")


def test_uncontrolled_matches_table1():
    r = simulate(Params(rm=0.0), periods=300)
    assert r.n_impacts == 0
    ptp_mm = 2 * r.amplitude * PAPER_RIG.x0 * 1e3
    # Table 1: 49.10 mm numerical, 50 mm experimental. Ours 49.25 mm: the averaged A1 (eq. (11))
    # gives 49.24 mm, and the simulated cycle is within 0.05 % of it, so 0.3 % above the paper's
    # numerical value (whose integration settings are not given).
    assert ptp_mm == pytest.approx(49.10, rel=0.01)
    # mean shift: first-order averaging gives beta A1^2 / 2 = -0.300 mm (experiment -0.30 mm);
    # the paper's numerical -0.40 mm is not reproduced by eq. (6) with eq. (12) values.
    assert r.mean * 10 == pytest.approx(-0.0099 * (0.16 / 0.0264) / 2 * 10, abs=0.01)
    f_hz = PAPER_RIG.hertz(r.Omega)
    assert 5.5 < f_hz < 6.5  # "6 Hz"; sqrt(763/0.56)/(2 pi) = 5.875 Hz


@pytest.mark.parametrize("d0,rm,paper", [(1.6, 0.08, 0.9484), (0.4, 0.15, 0.9308)])
def test_controlled_frequency_near_paper(d0, rm, paper):
    r = simulate(Params(d0=d0, rm=rm, chi=0.8), periods=600)
    assert r.status == "ok" and r.n_impacts > 0
    # ours: 0.9455 and 0.9249 (0.3 % and 0.6 % below the paper's ode45 values)
    assert r.Omega == pytest.approx(paper, rel=0.01)


def test_no_damper_is_uncontrolled():
    a = simulate(Params(rm=0.0, d0=0.5), periods=200)
    b = simulate(Params(rm=0.0, d0=2.0), periods=200)
    assert a.amplitude == b.amplitude and a.n_impacts == 0


def test_coexisting_attractors_are_listed():
    # d0 = 0.4, rm = 0.15: from rest the motion stays small, from the grown limit cycle it stays
    # large (seen also with the solve_ivp reference: Ac/Au 0.106 vs 0.947)
    from impactdamper.runtime.simulate import attractors

    groups = attractors(Params(d0=0.4, rm=0.15, chi=0.8), 2, periods=400)
    amps = sorted(g["Ac_over_Au"] for g in groups)
    assert len(groups) == 2
    assert amps[0] < 0.3 and amps[1] > 0.8
