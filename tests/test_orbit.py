"""Exact periodic orbits: fixed-point residual, multipliers, and what a simulation does near them."""
import numpy as np
import pytest

from impactdamper.runtime import integrator as ig
from impactdamper.runtime.orbit import find_orbit, return_map, return_map_jacobian
from impactdamper.runtime.params import Params

P = Params(d0=1.6, rm=0.08, chi=0.8)


@pytest.fixture(scope="module")
def orbit():
    return find_orbit(P, "RL")


def test_two_impact_orbit_is_a_fixed_point(orbit):
    assert orbit.converged
    u = np.array(orbit.section_state)
    Pu, T = return_map(u, P, "LR")
    assert np.linalg.norm(Pu - u) < 1e-9
    assert orbit.Omega == pytest.approx(0.9484, rel=0.005)  # the paper's value at this point


def test_multipliers_are_stable_under_the_difference_step(orbit):
    u = np.array(orbit.section_state)
    m1 = np.sort(np.abs(np.linalg.eigvals(return_map_jacobian(u, P, "LR", h=1e-5))))
    m2 = np.sort(np.abs(np.linalg.eigvals(return_map_jacobian(u, P, "LR", h=1e-7))))
    np.testing.assert_allclose(m1, m2, rtol=1e-3)


def test_unstable_orbit_is_left_by_the_simulation(orbit):
    # independent of the multipliers: start on the orbit, simulate; an unstable orbit is left
    assert orbit.stable is False
    u = np.array(orbit.section_state)
    y0 = np.array([u[0], u[1], u[0] + P.d0, u[2]])
    par = np.array(P.kernel_args)
    out = ig.integrate(y0, ig.FREE, 400 * 2 * np.pi / orbit.Omega, 0.0, 1.0, 1, par, 1e-12, 1e-14, 0.1,
                       5000, 10**8, 1e-6)
    walls = "".join("R" if w == 1 else "L" for w in out[2] if abs(w) == 1)
    assert walls[:10] == "LRLRLRLRLR"  # follows the orbit at first
    assert "LRLR" * 5 not in walls[-60:]  # and has left it by the end


def test_bad_pattern_is_an_input_error():
    from impactdamper.runtime.params import InputError

    with pytest.raises(InputError):
        find_orbit(P, "LX")
