"""An accelerometer's impact pulses (runtime/impulse_shape.py), on a signal made here from scratch.

Each sample is the acceleration averaged over its sample interval. The velocity is built on a grid 400
times finer than the samples: a harmonic background, and at each impact a jump spread over the contact
by a force profile that is neither the half-sine nor a sum of the fitter's modes (s^1.5 (Tc - s)^0.7,
skewed); the samples are differences of that velocity across each interval, divided by dt."""
import math

import numpy as np

from impactdamper.runtime import impulse_shape as isx

FS = 2000.0
DT = 1 / FS
OMEGA = 40.0  # rad/s
A = 0.01  # m
SUB = 400  # velocity grid points per sample


def _recording(Tc_s, seed=3, noise_share=1e-3, duration=6.0):
    rng = np.random.default_rng(seed)
    n = int(duration * FS)
    tf = (np.arange(n * SUB + 1) - SUB / 2) * DT / SUB  # fine grid from t_0 - dt/2
    v = A * OMEGA * np.cos(OMEGA * tf)
    times = np.arange(0.03, duration - 0.03, 0.0371) + rng.uniform(-0.004, 0.004, size=len(np.arange(0.03, duration - 0.03, 0.0371)))
    jumps = rng.uniform(0.04, 0.12, len(times)) * rng.choice([-1.0, 1.0], len(times))
    if Tc_s > 0:
        s = np.linspace(0, 1, 2001)
        f = s**1.5 * (1 - s) ** 0.7
        F = np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]))])
        F /= F[-1]  # the velocity's share of the jump taken up by time s Tc
    for ti, dv in zip(times, jumps):
        if Tc_s > 0:
            v += dv * np.interp((tf - ti) / Tc_s, s, F, left=0.0, right=1.0)
        else:
            v += dv * (tf > ti)
    a = (v[SUB::SUB] - v[:-SUB:SUB]) / DT  # each sample interval's mean acceleration
    t = np.arange(n) * DT
    sigma = noise_share * A * OMEGA**2
    return t, a + sigma * rng.standard_normal(n), times, sigma


def test_a_pulse_carries_the_whole_jump_and_a_mode_none_of_it():
    j = np.arange(-20, 21)
    for start, Tc in ((-0.3, 0.0), (0.27, 3.3), (-4.1, 11.0)):
        assert abs(np.sum(isx.pulse(j, start, Tc)) - 1) < 1e-12
        for k in (1, 2, 5):
            assert abs(np.sum(isx.pulse(j, start, Tc, k))) < 1e-12
    rigid = isx.pulse(j, 0.3, 0.0)
    assert rigid[j == 0][0] == 1 and np.count_nonzero(rigid) == 1  # one sample holds a rigid impact


def test_rigid_impacts_fit_to_the_noise():
    t, a, times, sigma = _recording(0.0)
    P = isx.Pulses(t, a, times, OMEGA)
    assert len(P.centres) > 0.9 * len(times)
    r, dv, _, _ = P.fit(0.0)
    z = math.sqrt(np.mean(r**2) / (sigma**2 * P.dof_share))
    assert 0.85 < z < 1.15
    fit = isx.best_contact(P, sigma**2 * P.dof_share, 1.0)
    # whatever duration is fitted, it takes up no more than its parameters would of noise: BIC prefers rigid
    drop = (np.sum(r**2) - fit["rss"]) / (sigma**2 * P.dof_share)
    assert drop < isx.parameters(P, fit) * math.log(r.size)


def test_a_skewed_contact_is_measured_with_its_duration():
    Tc = 4.0e-3
    t, a, times, sigma = _recording(Tc)
    P = isx.Pulses(t, a, times, OMEGA)
    rigid = np.sum(P.fit(0.0)[0] ** 2)
    fit = isx.best_contact(P, sigma**2 * P.dof_share, 1.0)
    assert abs(fit["Tc"] * DT / Tc - 1) < 0.1
    assert fit["K"] > 0  # not a half-sine: the data ask for shape modes
    assert 1 - math.sqrt(fit["rss"] / rigid) > 0.9
