"""The gap search takes a kink of a free flight for an impact only when a jump of the primary's velocity
explains it better than a step of its acceleration anywhere in the gap (runtime/gap_search.py,
_jump_beats_any_step), on exact piecewise solutions of the flight, not on the search's own columns."""
import math

import numpy as np
import pytest

from impactdamper.runtime.gap_search import _gap_statistic, _jump_beats_any_step
from impactdamper.runtime.impacts import velocity_jump_beats_step
from impactdamper.runtime.noise import NoiseModel

# the paper's rig with its damper (tests/test_diagnose.py): M = 0.56 kg, k = 763 N/m, m = 0.056 kg
M, K, m, G = 0.56, 763.0, 0.056, 9.81
W = math.sqrt(K / M)
FS = 2000.0
S = np.arange(int(0.4 * 2 * math.pi / W * FS)) / FS  # a gap of 0.4 periods
A = 0.01  # m


def _flight(at, after_w=W, dv=0.0, centre_after=0.0):
    """A free flight of amplitude A about 0 up to s = at, then from the same position, the velocity
    jumped by dv, at frequency after_w about centre_after (an acceleration step of after_w^2 centre_after)."""
    xj, vj = A * math.cos(W * at + 0.3), -A * W * math.sin(W * at + 0.3) + dv
    d = S - at
    after = centre_after + (xj - centre_after) * np.cos(after_w * d) + vj / after_w * np.sin(after_w * d)
    return np.where(S > at, after, A * np.cos(W * S + 0.3))


def _impacts_taken(y, sigma, seeds=20):
    """How many of `seeds` noisy copies the gap search would take an impact from (its jump's time, then the
    test against a step anywhere), with the jump's time at the largest |z|."""
    rng = np.random.default_rng(1)
    noise = NoiseModel(sigma=sigma, rho=np.array([1.0]))
    n = 0
    for _ in range(seeds):
        yy = y + sigma * rng.standard_normal(len(y))
        z, j, _ = _gap_statistic(yy, S, W, noise)
        n += bool(abs(z) > 6 and _jump_beats_any_step(yy, S, j, W, noise))
    return n


@pytest.mark.parametrize("at", [0.3, 0.5, 0.7])
def test_a_faint_impact_is_taken(at):
    # a missed impact of 0.008 m/s (0.12 of the guide-drag case's median jump) at 0.1 % noise
    assert _impacts_taken(_flight(at * S[-1], dv=0.008), 1e-5) >= 19


@pytest.mark.parametrize("at", [0.3, 0.5, 0.7])
def test_the_guides_dry_drag_reversing_is_no_impact(at):
    # the dry drag mu m g (mu = 0.3) on the loose mass's guide reverses: the primary's centre moves by 2 mu m g / k
    assert _impacts_taken(_flight(at * S[-1], centre_after=2 * 0.3 * m * G / K), 3e-6) <= 1


@pytest.mark.parametrize("at", [0.3, 0.5, 0.7])
def test_the_loose_mass_starting_to_ride_is_no_impact(at):
    # the loose mass comes to rest on its guide relative to the primary: the two move as one (mass M + m) and
    # the drag's reaction mu m g on the primary is gone
    y = _flight(at * S[-1], after_w=math.sqrt(K / (M + m)), centre_after=-0.3 * m * G / K)
    assert _impacts_taken(y, 3e-6) <= 1


@pytest.mark.parametrize("at", [0.3, 0.5, 0.7])
@pytest.mark.parametrize("kink", ["drag reversing", "starting to ride"])
def test_a_step_passes_for_a_jump_tested_at_the_jumps_own_time(at, kink):
    # why the step's own time is searched: the best velocity jump sits away from the step it imitates, and
    # there a step is a worse fit than the jump (the test the gap search used before)
    y = (_flight(at * S[-1], centre_after=2 * 0.3 * m * G / K) if kink == "drag reversing" else
         _flight(at * S[-1], after_w=math.sqrt(K / (M + m)), centre_after=-0.3 * m * G / K))
    z, j, _ = _gap_statistic(y, S, W, NoiseModel(sigma=3e-6, rho=np.array([1.0])))
    assert abs(z) > 6 and abs(S[j] - at * S[-1]) * FS > 5
    ws = W * S
    assert velocity_jump_beats_step(y, S, S[j], W, np.column_stack([np.ones_like(S), np.cos(ws), np.sin(ws)]))
