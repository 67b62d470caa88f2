"""Test-only recordings of a friction oscillator, written apart from runtime/ (its own SI model).

M X'' + k X = F(V0 - X'), F a friction characteristic given in SI, integrated with solve_ivp
(DOP853, tight tolerance) and sampled like a data logger: Gaussian noise, a few impulsive spikes.
"""
import json
import math

import numpy as np
from scipy.integrate import solve_ivp

PAPER = dict(M=0.56, k=763.0, x0=0.010, V0=0.1, alpha=-0.04, beta=-0.0099, gamma=0.0088)


def cubic_friction(M, k, x0, V0, alpha, beta, gamma, **_):
    """F(s) whose Taylor series at V0 has the paper's definitions of alpha, beta, gamma exactly."""
    F0 = k * x0
    F1 = alpha * math.sqrt(M * k)
    F2 = 2 * beta * M * k / F0
    F3 = 6 * gamma * (M * k) ** 1.5 / F0**2

    def F(s):
        d = s - V0
        return F0 + F1 * d + F2 * d**2 / 2 + F3 * d**3 / 6

    return F


def jumping_flight(seconds, dv, rng, omega, amplitude, fs):
    """Harmonic motion (omega, from x = amplitude at rest) whose velocity jumps by +-dv (alternating walls)
    every 0.25-0.45 periods, like a damper's impacts: (t, x, jump samples)."""
    t = np.arange(int(seconds * fs)) / fs
    period = 2 * math.pi / omega
    times, s = [], 0.1
    while s < seconds - 0.1:
        times.append(s)
        s += period * rng.uniform(0.25, 0.45)
    x = np.empty_like(t)
    x0, v0, t0, k, sign = amplitude, 0.0, 0.0, 0, 1.0
    for i, ti in enumerate(t):
        while k < len(times) and ti >= times[k]:  # advance the state to the jump, jump
            s = times[k] - t0
            x0, v0 = (x0 * math.cos(omega * s) + v0 / omega * math.sin(omega * s),
                      -x0 * omega * math.sin(omega * s) + v0 * math.cos(omega * s) + sign * dv)
            sign, t0, k = -sign, times[k], k + 1
        s = ti - t0
        x[i] = x0 * math.cos(omega * s) + v0 / omega * math.sin(omega * s)
    return t, x, np.searchsorted(t, times)


def simulate_recording(duration, fs, rig=PAPER, X_start=None, V_start=0.0, noise=2e-5, spikes=0, spike_size=5e-3,
                       friction=None, seed=0):
    """(t, X) sampled at fs Hz; starts at X_start (default: 1 % of x0 off equilibrium), from rest."""
    M, k, x0, V0 = rig["M"], rig["k"], rig["x0"], rig["V0"]
    F = friction or cubic_friction(**rig)
    X_start = x0 * 1.01 if X_start is None else X_start

    def f(t, y):
        return [y[1], (F(V0 - y[1]) - k * y[0]) / M]

    t = np.arange(int(duration * fs)) / fs
    sol = solve_ivp(f, (0, t[-1]), [X_start, V_start], method="DOP853", t_eval=t, rtol=1e-11, atol=1e-14)
    rng = np.random.default_rng(seed)
    X = sol.y[0] + noise * rng.standard_normal(len(t))
    idx = rng.choice(np.arange(10, len(t) - 10), size=spikes, replace=False)
    X[idx] += spike_size * rng.choice([-1, 1], size=spikes)
    return t, X


def write(tmp_path, name, t, X, rig_sheet):
    csv = tmp_path / f"{name}.csv"
    np.savetxt(csv, np.column_stack([t, X]), delimiter=",", header="time_s,displacement_m", comments="", fmt="%.10g")
    (tmp_path / f"{name}.json").write_text(json.dumps(rig_sheet))
    return csv
