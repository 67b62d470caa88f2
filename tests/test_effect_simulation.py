"""runtime/effect_simulation.py against independent computations: the project's event-driven simulator for
the paper's model, solve_ivp with the effects' force laws written out here, and np.interp for the
restitution curve."""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from impactdamper.runtime import effect_simulation as es
from impactdamper.runtime.simulation_check import simulate_damper

FRIC = np.array([-0.04, -0.0099, 0.0088])


def run(y0, n, dtau, d0=1.2, rm=0.1, chi=0.7, kind=es.NO_LAW, a=(0.0,), proj=((0.0,),), centre=0.0, half=1.0,
        drag=(0.0, 0.0), nodes=(), chis=()):
    return es.simulate_effects(np.array(y0, float), n, dtau, FRIC, d0, rm, chi, np.array(nodes, float),
                               np.array(chis, float), 1.0, kind, np.array(a, float), np.array(proj, float),
                               centre, half, 1.0, np.array(drag, float), 10000)


def test_without_effects_it_is_the_papers_model_as_the_project_simulator_has_it():
    # two integrators of the same impacting motion: equal over a short span (RK4 at 400 steps per period
    # and DOP853 at rtol 1e-9 differ by ~1e-6 before the sensitivity to the start grows)
    n, dtau = 400, 2 * math.pi / 64
    u, t, w, nev, status = run([0.5, 1.5, 0.5, 1.5], n, dtau)
    ref, rt, rw, rstatus = simulate_damper(0.5, 1.5, n, dtau, *FRIC, 1.2, 0.1, 0.7)
    assert status == es.OK and nev > 5
    assert np.max(np.abs(u - ref)) < 1e-4
    assert np.allclose(t, rt[:len(t)], atol=1e-5) and np.array_equal(w, rw[:len(w)])


def free_flight(y0, n, dtau, extra):
    """solve_ivp reference with walls out of reach: u'' = -u - h(u') - f(u, u', w)."""
    al, be, ga = FRIC

    def f(t, y):
        u, v, x2, v2 = y
        a1, a2 = extra(u, v, v2 - v)
        return [v, -u - (al * v - be * v * v + ga * v**3) + a1, v2, a2]

    tt = dtau * np.arange(n)
    return solve_ivp(f, (0, tt[-1]), y0, t_eval=tt, rtol=1e-11, atol=1e-12, method="DOP853").y[0]


def test_a_spring_law_moves_the_flight_as_its_force_says():
    # g_2 = T_2(z) less its tangent at u = 0, z = (u - c) / h: 2 (u / h)^2 exactly; f = k2 g_2
    k2, c, h = 0.05, 0.3, 2.0
    n, dtau = 300, 2 * math.pi / 64
    u, *_, status = run([1.0, 0.0, 1.0, 0.0], n, dtau, d0=1e6, kind=es.SPRING, a=[k2] + [0.0] * 6,
                        proj=np.zeros((2, 7)), centre=c, half=h)
    ref = free_flight([1.0, 0.0, 1.0, 0.0], n, dtau, lambda u, v, w: (-k2 * 2 * (u / h) ** 2, 0.0))
    assert status == es.OK and np.max(np.abs(u - ref)) < 1e-7
    base, *_ = run([1.0, 0.0, 1.0, 0.0], n, dtau, d0=1e6)
    assert np.max(np.abs(base - ref)) > 1e-2  # the law matters at this size


def test_the_guides_drag_decelerates_the_secondary_and_loads_the_primary():
    cd, mu, rm = 0.02, 0.01, 0.1
    n, dtau = 300, 2 * math.pi / 64
    y0 = [1.0, 0.0, 1.0, 0.5]  # the secondary slides on its guide
    u, *_, status = run(y0, n, dtau, d0=1e6, rm=rm, drag=(cd, mu))
    drag = lambda w: cd * w + mu * math.tanh(w / 0.01)  # noqa: E731
    ref = free_flight(y0, n, dtau, lambda u, v, w: (drag(w), -drag(w) / rm))
    assert status == es.OK and np.max(np.abs(u - ref)) < 1e-6


def test_the_restitution_curve_is_linear_between_nodes_and_flat_beyond():
    nodes, chis = np.array([0.2, 0.8, 1.5]), np.array([0.5, 0.75, 0.6])
    for s in (0.0, 0.2, 0.5, 0.8, 1.1, 1.5, 3.0):
        assert es._chi_at(s, 0.7, nodes, chis) == pytest.approx(np.interp(s, nodes, chis), abs=1e-12)
    assert es._chi_at(1.0, 0.7, np.empty(0), np.empty(0)) == 0.7
