"""`unexplained` asks for a residual with the motion's structure (runtime/verdict.py, NOISE_STRUCTURE): a
left-out force of the free flight is a function of the state, noise is not. The recordings are made by
the test-only simulator (tests/diagnose_catalogue.py); the understated noise is made by dividing a clean
recording's measured noise level by a known factor, so the truth of each case is known by construction."""
import math

import numpy as np
import pytest
from diagnose_catalogue import PAPER, simulate, write
from scipy.signal import lfilter

from impactdamper.runtime import verdict
from impactdamper.runtime.baseline import build_context
from impactdamper.runtime.recording import load_recording

UNDERSTATED = 4.0  # past the clean limit (2.29) and the null model's ratio (3.0) on a clean recording


def _ctx(tmp_path, effect=None, magnitude=0.0):
    t, X = simulate(PAPER, duration=8.0, effect=effect, magnitude=magnitude, noise=2e-5, spikes=0, seed=11)
    return build_context(load_recording(write(tmp_path, "rec", t, X, PAPER)))


def _understate(ctx, factor):
    """The noise level the estimate would give if it missed all but 1/factor of it."""
    ctx.noise.sigma /= factor
    ctx.sigma_x /= factor
    for g in ctx.groups.values():
        g.sigma = g.sigma / factor


def test_clean_recording_with_understated_noise_is_none(tmp_path):
    ctx = _ctx(tmp_path)
    _understate(ctx, UNDERSTATED)
    assert ctx.groups["free_flight"].misfit > UNDERSTATED * 0.8  # the misfit is the understatement's
    v, best = verdict.decide(ctx, [], {})
    assert best is None
    assert v["effect"] == "none", v["explanation"]
    assert v.get("noise_level_understated"), v["explanation"]
    # the replicates' residual is noise: features of (u, u') explain a few per cent of it at most
    assert ctx.null["structure"] and max(ctx.null["structure"]) < verdict.NOISE_ONLY_STRUCTURE


def test_a_force_of_the_state_stays_unexplained(tmp_path):
    """A quintic friction term (k x0 * 0.05 u'^5), with no candidate offered: its residual is a law of
    (u, u'), so the verdict is `unexplained`, never the understated noise's `none`."""
    ctx = _ctx(tmp_path, "friction_higher_order", 0.05)
    v, _ = verdict.decide(ctx, [], {})
    assert v["effect"] == "unexplained", v["explanation"]
    assert v["structure"]["explained_fraction"] > verdict.NOISE_STRUCTURE * verdict.null_model.structure_floor(ctx.null)


@pytest.mark.parametrize("phi", [0.95, 0.97])
def test_ar1_noise_whose_knee_no_fit_reaches_is_a_lower_bound(phi):
    """An AR(1) sensor noise whose half-power frequency, (1 - phi) / (2 pi sqrt(phi)) x fs = 16 and 10 Hz,
    lies below a third of the lowest frequency any local fit measures: its level is flagged a lower bound
    or measured, never extrapolated by an AR(1) of smaller phi (before the AR(1)s were held to the same
    knees as the low-passes: phi 0.97 gave 0.49 x the true sigma, unflagged; a blind recording with phi
    0.944, 0.43 x)."""
    from impactdamper.runtime.noise import estimate_noise

    fs, omega, amp = 2000.0, 36.9, 0.02
    t = np.arange(20000) / fs
    x = amp * np.sin(omega * t)
    e = lfilter([1.0], [1.0, -phi], np.random.default_rng(int(phi * 100)).standard_normal(len(t)))
    e *= 60e-6 / e.std()
    nm = estimate_noise(x + e, 2 * math.pi / omega, 1 / fs, exclude=np.zeros(len(t), bool), long_fit=True)
    assert nm.lower_bound or nm.sigma == pytest.approx(60e-6, rel=0.15), nm.sigma
