"""Exact periodic orbits: fixed-point residual, multipliers, and what a simulation does near them."""
import numpy as np
import pytest

from impactdamper.runtime import integrator as ig
from impactdamper.runtime.orbit import find_orbit, return_map, return_map_jacobian, return_map_jacobian_fd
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


@pytest.mark.parametrize("where", ["on the orbit", "off the orbit"])
def test_saltation_jacobian_matches_finite_differences(orbit, where):
    # variational equations + saltation matrices against central differences of the map itself
    u = np.array(orbit.section_state) + (0.0 if where == "on the orbit" else np.array([0.02, -0.03, 0.05]))
    J = return_map_jacobian(u, P, "LR")
    J_fd = return_map_jacobian_fd(u, P, "LR", h=1e-6)
    np.testing.assert_allclose(J, J_fd, rtol=2e-5, atol=2e-5 * np.abs(J_fd).max())
    m = np.sort(np.abs(np.linalg.eigvals(J)))
    m_fd = np.sort(np.abs(np.linalg.eigvals(J_fd)))
    np.testing.assert_allclose(m, m_fd, rtol=1e-4)


def test_period_doubled_pattern_squares_the_multipliers(orbit):
    # the RL orbit is also a fixed point of the RLRL map; its multipliers there are the squares
    twice = find_orbit(P, "RLRL", guess=orbit.section_state)
    assert twice.converged
    np.testing.assert_allclose(twice.section_state, orbit.section_state, atol=1e-8)
    assert twice.Omega == pytest.approx(orbit.Omega / 2, rel=1e-9)
    m1 = np.array([complex(*z) for z in orbit.multipliers])
    m2 = np.array([complex(*z) for z in twice.multipliers])
    np.testing.assert_allclose(np.sort(np.abs(m2)), np.sort(np.abs(m1) ** 2), rtol=1e-6)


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


def test_simulated_attractor_at_small_clearance_is_a_stable_orbit():
    # d0 = 0.4, rm = 0.15: the simulation settles to three impacts on each wall per cycle; shooting
    # from there converges to an exact orbit whose multipliers say stable, and whose frequency is
    # the simulation's own spectral peak (measured independently, from the samples)
    from impactdamper.runtime.orbit import guess_from_simulation
    from impactdamper.runtime.simulate import simulate

    p = Params(d0=0.4, rm=0.15, chi=0.8)
    pattern, u = guess_from_simulation(p)
    o = find_orbit(p, pattern, guess=u)
    assert o.converged and o.stable
    assert sorted(pattern) == sorted("RRRLLL")
    assert max(abs(complex(*m)) for m in o.multipliers) < 1
    assert o.Omega == pytest.approx(simulate(p).Omega, abs=2e-3)


def test_continuation_follows_the_orbit_found_from_scratch():
    from impactdamper.runtime.orbit import continue_orbit

    orbits = continue_orbit(P, [1.4, 1.5, 1.6])
    assert all(o.converged for o in orbits)
    assert orbits[-1].Omega == pytest.approx(find_orbit(P).Omega, rel=1e-9)
    assert orbits[0].Omega > orbits[1].Omega > orbits[2].Omega  # Omega falls with d0 on this branch
