"""Is the simulated motion the exact orbit? Measured on the impact section (issue 15, item 6)."""
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from impactdamper.runtime.orbit import (find_orbit, guess_from_simulation, is_on_orbit, orbit_section_states,
                                        section_distance, simulated_motion_state)
from impactdamper.runtime.params import Params
from impactdamper.runtime.simulate import start_state

sys.path.insert(0, str(Path(__file__).parent))
from reference_sim import reference_run  # noqa: E402

P04 = Params(d0=0.4, rm=0.15, chi=0.8)


@pytest.fixture(scope="module")
def orbit04():
    pattern, u = guess_from_simulation(P04)
    o = find_orbit(P04, pattern, guess=u)
    assert o.converged and o.stable
    return o


def test_independent_simulator_settles_on_the_stable_orbit(orbit04):
    # solve_ivp with its own force and impact law, from the same limit-cycle start: after 150 periods
    # its post-impact states at the right wall are the orbit's (to the reference's accuracy)
    y0, _ = start_state("limit-cycle", P04)
    imp, segs = reference_run(y0, 150 * 2 * math.pi, P04.alpha, P04.beta, P04.gamma, P04.d0, P04.rm, P04.chi,
                              rtol=1e-11, atol=1e-13, max_step=0.05)
    ref = orbit_section_states(orbit04, P04)
    post = []
    for (t, wall), seg in zip(imp, segs[1:]):  # each impact ends a segment; the next starts after it
        if wall == 1 and t > 140 * 2 * math.pi:
            y = seg[2](seg[0])
            post.append([y[0], y[1], y[3]])
    assert len(post) >= 10
    dist = max(np.min(np.linalg.norm(ref - p, axis=1)) for p in post)
    assert dist < 1e-6


def test_section_distance_is_zero_on_the_orbit_and_tells_rotations_apart(orbit04):
    y, _ = simulated_motion_state(P04)
    assert is_on_orbit(section_distance(P04, orbit04, y), orbit04)
    # the orbit's three right-wall states are distinct points of one orbit, far apart
    ref = orbit_section_states(orbit04, P04)
    assert len(ref) == 3 and min(np.linalg.norm(ref[i] - ref[j]) for i in range(3) for j in range(i)) > 0.5


def test_unstable_orbit_is_not_the_simulated_motion():
    # at d0 = 1.6 the RL orbit is unstable: the simulated motion is far from it on the section
    p = Params(d0=1.6, rm=0.08, chi=0.8)
    o = find_orbit(p, "RL")
    y, _ = simulated_motion_state(p)
    d = section_distance(p, o, y)
    assert not is_on_orbit(d, o) and d > 1e-3


def test_chaotic_attractor_with_the_same_walls_is_told_apart_by_the_section(orbit04):
    # a start that `simulate --starts 4` draws: the walls run RRRLLL as on the stable orbit, at the
    # same amplitude, but the motion is chaotic (the independent estimate: +0.045 per tau)
    from impactdamper.runtime.lyapunov import steady_motion

    start = [0.6744, -1.133, 0.3071, 0.0]
    m = steady_motion(P04, start=start)
    assert m.cls == "chaotic" and m.ci[0] > 0
    assert m.lyapunov == pytest.approx(0.045, abs=0.01)
    y, _ = simulated_motion_state(P04, start=",".join(map(str, start)))
    assert section_distance(P04, orbit04, y) > 0.1
