"""Test-only recordings of a slider on a track whose friction varies along it (written apart from
runtime/: solve_ivp, its own friction law and its own profile form).

Non-dimensional model (u = X/x0 - 1, tau = omega t): the friction force, in units of k x0, is
(1 + p(s)) (1 - h(u')) with h(u') = a tanh(u') + g u'^3 (not the paper's cubic series) and the
track profile p multiplying the whole friction (the candidate adds a level instead):

    u'' + u = p(s) - (1 + p(s)) h(u'),    s = v_b tau - u   (the slider's position along the track)

p(s) is a sum of four sinusoids of random wavelengths (8 to 30 natural periods of drive travel) and
phases, scaled to a given RMS. SI at the boundary: x0, omega and V = v_b x0 omega.
"""
from __future__ import annotations

import json
import math

import numpy as np
from scipy.integrate import solve_ivp

A_LIN, G_CUB = -0.12, 0.4  # h(u') = a tanh(u') + g u'^3: a self-excited cycle of amplitude about 0.6
V_B = 3.0  # drive speed, units x0 omega: above the cycle's velocity amplitude, so the slider never sticks
X0, OMEGA, MASS = 1.0e-3, 100.0, 0.02  # m, rad/s, kg (k = M omega^2 = 200 N/m)


def profile(rms, seed):
    rng = np.random.default_rng(seed)
    lam = rng.uniform(8, 30, 4) * V_B * 2 * math.pi  # wavelengths in s: 8-30 periods of drive travel (slow)
    ph = rng.uniform(0, 2 * math.pi, 4)
    amp = rng.uniform(0.5, 1.0, 4)
    amp *= rms / math.sqrt(0.5 * np.sum(amp**2)) if rms > 0 else 0.0
    return lambda s: float(np.sum(amp * np.sin(2 * math.pi * s / lam + ph)))


def record(path_stem, rms, seed, periods=60, fs=2000.0, noise=0.003):
    """Write STEM.csv and STEM.json; returns (csv, json). noise: white, as a fraction of the amplitude."""
    p = profile(rms, seed)

    def rhs(tau, y):
        u, up = y
        s = V_B * tau - u
        h = A_LIN * math.tanh(up) + G_CUB * up**3
        return [up, -u + p(s) - (1 + p(s)) * h]

    T = periods * 2 * math.pi
    warm = 40 * 2 * math.pi  # grow onto the cycle first (on a stretch of track before the recording)
    dtau = OMEGA / fs
    tau = np.arange(0, T, dtau)
    sol0 = solve_ivp(rhs, (-warm, 0), [0.3, 0.0], rtol=1e-9, atol=1e-11, t_eval=[0.0])
    sol = solve_ivp(rhs, (0, T), sol0.y[:, -1], rtol=1e-9, atol=1e-11, t_eval=tau, max_step=0.05)
    u = sol.y[0]
    x = X0 * (1 + u)
    rng = np.random.default_rng(10_000 + seed)
    x = x + noise * X0 * 0.5 * np.ptp(u) * rng.standard_normal(len(x))
    t = tau / OMEGA
    csv, js = f"{path_stem}.csv", f"{path_stem}.json"
    with open(csv, "w") as fh:
        fh.write("time_s,displacement_m\n")
        for a, b in zip(t, x):
            fh.write(f"{a:.6f},{b:.9e}\n")
    with open(js, "w") as fh:
        json.dump({"primary_mass_kg": MASS, "spring_stiffness_N_per_m": MASS * OMEGA**2,
                   "belt_speed_m_per_s": V_B * X0 * OMEGA}, fh)
    return csv, js
