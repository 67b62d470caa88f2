"""The local impact fits with the noise's covariance (impacts.fit_impacts(whiten=True)): band-limited noise
is not taken for a contact, a contact is, and the covariance behind it is the noise's own."""
import math

import numpy as np
import pytest
from scipy.signal import lfilter

from impactdamper.runtime.impacts import fit_impacts
from impactdamper.runtime.noise import WHITE_FLOOR, NoiseModel

OMEGA, FS, A, PHI = 40.0, 2000.0, 0.02, 0.6  # PHI: 4 samples per independent one


def response(s, Tc, pulse="box"):
    """Displacement of an undamped oscillator (OMEGA) after a unit velocity change spread over Tc as a
    constant force (a box, unlike the candidate's half-sine pulse) or as a half-sine; Tc = 0: an
    instantaneous jump."""
    s = np.asarray(s, float)
    w = OMEGA
    if Tc == 0:
        return np.where(s > 0, np.sin(w * s) / w, 0.0)
    if pulse == "half-sine":  # the convolution of the force pulse with sin(w s) / w, by quadrature
        tau = np.linspace(0, Tc, 801)
        f = math.pi / (2 * Tc) * np.sin(math.pi * tau / Tc)
        out = np.zeros_like(s)
        on = s > 0
        k = np.clip(np.searchsorted(tau, s[on]), 1, len(tau))
        for j, (sj, kj) in enumerate(zip(s[on], k)):
            g = f[:kj] * np.sin(w * (sj - tau[:kj])) / w
            out[np.flatnonzero(on)[j]] = np.trapezoid(g, tau[:kj]) if kj > 1 else 0.0
        return out
    during = (1 - np.cos(w * s)) / (w**2 * Tc)
    after = (np.cos(w * (s - Tc)) - np.cos(w * s)) / (w**2 * Tc)
    return np.where(s <= 0, 0.0, np.where(s <= Tc, during, after))


def recording(Tc, seed, level=0.003, pulse="box"):
    """Harmonic motion with velocity jumps of +-0.1 m/s every 0.3-0.45 periods, AR(1) noise of level x the
    amplitude (level): (t, x, jump samples, walls, noise model with the AR(1)'s true autocorrelation)."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(6 * FS)) / FS
    period = 2 * math.pi / OMEGA
    times, s = [], 0.1
    while s < t[-1] - 0.1:
        times.append(s)
        s += period * rng.uniform(0.3, 0.45)
    x = A * np.cos(OMEGA * t)
    walls = np.array([1 if k % 2 == 0 else -1 for k in range(len(times))])
    for tk, wall in zip(times, walls):
        near = (t > tk) & (t < tk + 0.5)  # (the rest of the response, by its closed form below)
        x[near] += -wall * 0.1 * response(t[near] - tk, Tc, pulse)
        if Tc > 0:
            tail = t >= tk + 0.5
            s0 = np.array([0.5 - 1 / FS, 0.5])  # continue the free oscillation from its last two samples
            y = response(s0, Tc, pulse)
            a = (y[1] * math.cos(OMEGA * s0[0]) - y[0] * math.cos(OMEGA * s0[1])) / math.sin(OMEGA * (s0[1] - s0[0]))
            b = (y[0] * math.sin(OMEGA * s0[1]) - y[1] * math.sin(OMEGA * s0[0])) / math.sin(OMEGA * (s0[1] - s0[0]))
            x[tail] += -wall * 0.1 * (a * np.sin(OMEGA * (t[tail] - tk)) + b * np.cos(OMEGA * (t[tail] - tk)))
        else:
            x[t >= tk + 0.5] += -wall * 0.1 * response(t[t >= tk + 0.5] - tk, 0.0)
    sigma = level * A
    e = lfilter([1.0], [1.0, -PHI], rng.standard_normal(len(t)))
    x = x + sigma * e / e.std()
    noise = NoiseModel(sigma, PHI ** np.arange(60))
    return t, x, np.searchsorted(t, np.array(times) + Tc / 2), walls, noise


def chi2_by_duration(t, x, peaks, walls, noise, Tcs, whiten=True):
    W = max(5, int(round(2 * math.pi / OMEGA / 25 * FS)))
    out = []
    for Tc in Tcs:
        im = fit_impacts(t, x, peaks, walls, W, Tc=Tc, noise=noise, whiten=whiten)
        out.append(np.sum(im.shape_chi2) if whiten else np.sum(im.shape_r**2) / noise.sigma**2)
    return np.array(out)


def test_covariance_is_the_noises_autocorrelation_with_a_white_floor():
    s = 2e-5
    white = NoiseModel(s, np.ones(1)).covariance(12)
    assert np.allclose(white, (1 + WHITE_FLOOR) * s**2 * np.eye(12))
    C = NoiseModel(s, PHI ** np.arange(60)).covariance(40)
    i, j = np.indices(C.shape)
    assert np.allclose(C, s**2 * (PHI ** np.abs(i - j) + WHITE_FLOOR * (i == j)), atol=1e-3 * s**2)
    # an autocorrelation cut at its last lag is not positive definite: the covariance still is
    cut = NoiseModel(s, np.array([1.0, 0.95, 0.9])).covariance(30)
    assert np.linalg.eigvalsh(cut).min() > 0


TCS = np.linspace(0, 0.01, 6)


@pytest.mark.parametrize("seed, level", [(1, 0.003), (7, 0.001)])
def test_band_limited_noise_is_not_taken_for_a_contact(seed, level):
    t, x, peaks, walls, noise = recording(0.0, seed, level)
    chi2 = chi2_by_duration(t, x, peaks, walls, noise, TCS)
    # rigid impacts: the likelihood ratio of the best contact duration is a chi^2 of one parameter's
    # (on its boundary), above 10.8 once in a thousand
    assert chi2[0] - chi2.min() < 10.8


@pytest.mark.parametrize("seed", [5])
def test_a_contact_unlike_the_candidates_is_seen_with_its_duration(seed):
    Tc_box = 0.005
    t, x, peaks, walls, noise = recording(Tc_box, seed, level=0.001)
    chi2 = chi2_by_duration(t, x, peaks, walls, noise, TCS)
    assert chi2[0] - chi2.min() > 30
    # the candidate's half-sine pulse of duration T has the box's spread (variance of the force's time)
    # when T^2 (1/4 - 2/pi^2) = Tc^2 / 12: T = 1.33 Tc
    equivalent = Tc_box * math.sqrt(1 / 12 / (0.25 - 2 / math.pi**2))
    assert TCS[np.argmin(chi2)] == pytest.approx(equivalent, rel=0.3)



def halves_ratio(t, x, peaks, walls, noise, T):
    """The smaller of the two halves' likelihood ratios of a contact of duration T against rigid impacts."""
    W = max(5, int(round(2 * math.pi / OMEGA / 25 * FS)))
    a, b = (fit_impacts(t, x, peaks, walls, W, Tc=Tc, noise=noise, whiten=True) for Tc in (0.0, T))
    return min(np.sum(a.shape_chi2[a.impact_block == k]) - np.sum(b.shape_chi2[b.impact_block == k]) for k in (0, 1))


def test_the_shortest_contact_by_simulation_is_the_one_a_real_contact_shows_above():
    """candidates._shortest_contact adds a contact to the rigid fits with the noise simulated; on recordings
    with a real contact (half-sine, other noise), one 1.6 x that long shows a ratio above the level on both
    halves, one 0.6 x that long does not."""
    from types import SimpleNamespace
    from impactdamper.runtime.candidates import _shortest_contact
    level = 10.8
    W = max(5, int(round(2 * math.pi / OMEGA / 25 * FS)))
    t, x, peaks, walls, noise = recording(0.0, 11, level=0.001)

    def shape(Tc, xs=x):
        return fit_impacts(t, xs, peaks, walls, W, Tc=Tc, noise=noise, whiten=True)
    T = _shortest_contact(SimpleNamespace(t=t, x=x, noise=noise), shape, shape(0.0), lambda lr: min(lr) >= level,
                          2.5 * W / FS)
    assert T is not None
    for factor, above in ((1.6, True), (0.6, False)):
        t, x, peaks, walls, noise = recording(factor * T, 12, level=0.001, pulse="half-sine")
        assert (halves_ratio(t, x, peaks, walls, noise, factor * T) > level) == above, (factor, T)
