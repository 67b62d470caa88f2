"""Test-only recordings with concealed physics, from a simulator written apart from runtime/ (SI, solve_ivp).

Its force laws are its own: a dimensional friction curve, a spring with a cubic term about its
unstretched length, Kelvin-Voigt contacts, a restitution law, Coulomb/viscous drag on the loose
mass, walls that may be off-centre, and a stick phase with static friction. The diagnosis is never
told which is on.
"""
import json
import math

import numpy as np
from scipy.integrate import solve_ivp

from fp_reproducible import reproducible
from synthetic import cubic_friction

PAPER = dict(M=0.56, k=763.0, x0=0.010, V0=2.0, alpha=-0.04, beta=-0.0099, gamma=0.0088)
OTHER = dict(M=0.30, k=400.0, x0=0.006, V0=1.5, alpha=-0.05, beta=0.008, gamma=0.012)
G = 9.81


@reproducible
def simulate(rig, duration=8.0, fs=2000.0, damper=None, effect=None, magnitude=0.0, noise=1e-5, spikes=5, seed=0,
             start=1.5):
    """(t, X) of the primary. damper: dict(m, d, chi) or None. effect: one of the catalogue's ids."""
    M, k, x0, V0 = rig["M"], rig["k"], rig["x0"], rig["V0"]
    F = cubic_friction(**rig)
    omega = math.sqrt(k / M)

    def friction(X_dot):
        f = F(V0 - X_dot)
        if effect == "friction_higher_order":
            # a quartic/quintic tail of the friction curve: force k x0 * magnitude * (u')^5 against the motion
            up = X_dot / (x0 * omega)
            f -= k * x0 * magnitude * up**5
        return f

    def spring(X):
        if effect == "spring_nonlinearity":
            return k * X + k * magnitude * (X - x0) ** 3 / x0**2
        return k * X

    t_eval = np.arange(int(duration * fs)) / fs
    rng = np.random.default_rng(seed)
    X_start = x0 * (1 + start)
    if damper is None:
        X = _single(M, friction, spring, V0, X_start, t_eval, effect, magnitude, x0, omega, F)
    else:
        X = _with_damper(M, friction, spring, damper, X_start, t_eval, effect, magnitude, x0, omega)
    X = X + noise * rng.standard_normal(len(X))
    idx = rng.choice(np.arange(20, len(X) - 20), size=spikes, replace=False)
    X[idx] += 3e-3 * rng.choice([-1, 1], size=spikes)
    return t_eval, X


def _single(M, friction, spring, V0, X_start, t_eval, effect, magnitude, x0, omega, F):
    if effect != "stick_slip":
        sol = solve_ivp(lambda t, y: [y[1], (friction(y[1]) - spring(y[0])) / M], (0, t_eval[-1]), [X_start, 0.0],
                        t_eval=t_eval, method="DOP853", rtol=1e-10, atol=1e-13)
        return sol.y[0]
    # stick-slip: belt speed V0 below the motion's peak velocity; static friction F(0+) (1 + magnitude)
    Fs = F(0.0) * (1 + magnitude)
    out = np.empty(len(t_eval))
    t, y, stuck = 0.0, np.array([X_start, 0.0]), False
    T = t_eval[-1]
    while t < T - 1e-12:
        if stuck:
            # moves with the belt until the spring force exceeds static friction
            from scipy.optimize import brentq

            X_rel = brentq(lambda X: spring(X) - Fs, y[0], y[0] + 10 * x0)
            t_end = min(T, t + (X_rel - y[0]) / V0)
            sel = (t_eval >= t) & (t_eval <= t_end)
            out[sel] = y[0] + V0 * (t_eval[sel] - t)
            y = np.array([y[0] + V0 * (t_end - t), V0 * (1 - 1e-9)])
            t, stuck = t_end, False
            continue

        def reach_belt(t, y):
            return V0 - y[1]

        reach_belt.terminal, reach_belt.direction = True, -1
        sol = solve_ivp(lambda t, y: [y[1], (friction(y[1]) - spring(y[0])) / M], (t, T), y, events=reach_belt,
                        method="DOP853", rtol=1e-10, atol=1e-13, dense_output=True)
        sel = (t_eval >= t) & (t_eval <= sol.t[-1])
        out[sel] = sol.sol(t_eval[sel])[0]
        t, y = sol.t[-1], sol.y[:, -1]
        if sol.status == 1:
            stuck = spring(y[0]) < Fs
            if not stuck:
                y = y.copy()
                y[1] = V0 * (1 - 1e-9)
    return out


def _with_damper(M, friction, spring, damper, X_start, t_eval, effect, magnitude, x0, omega):
    m, d, chi = damper["m"], damper["d"], damper["chi"]
    e = magnitude * d / 2 if effect == "clearance_asymmetry" else 0.0
    right, left = d / 2 + e, d / 2 - e  # wall positions relative to the primary

    def drag(rel):  # on the secondary, rel = X2' - X1'
        if effect != "secondary_friction":
            return 0.0
        return -magnitude * m * G * math.tanh(rel / 1e-3)

    def chi_of(v):
        if effect == "restitution_velocity":
            return max(0.05, chi - magnitude * abs(v))
        return chi

    if effect == "contact_compliance":
        # Kelvin-Voigt walls: contact duration Tc = magnitude (s), restitution about chi
        m_eff = m * M / (m + M)
        kc = m_eff * math.pi**2 / magnitude**2
        zeta = -math.log(chi) / math.sqrt(math.pi**2 + math.log(chi) ** 2)
        cc = 2 * zeta * math.sqrt(kc * m_eff)

        def rhs(t, y):
            X, V, X2, V2 = y
            rel = X2 - X
            pen = max(0.0, rel - right) + min(0.0, rel + left)
            fc = 0.0
            if pen != 0.0:
                fc = -(kc * pen + cc * (V2 - V))  # on the secondary
                if fc * pen > 0:  # a contact cannot pull
                    fc = 0.0
            return [V, (friction(V) - spring(X) - fc) / M, V2, fc / m]

        sol = solve_ivp(rhs, (0, t_eval[-1]), [X_start, 0.0, X_start, 0.0], t_eval=t_eval, method="DOP853",
                        rtol=1e-9, atol=1e-12, max_step=magnitude / 8)
        return sol.y[0]

    def rhs(t, y):
        X, V, X2, V2 = y
        f = drag(V2 - V)
        return [V, (friction(V) - spring(X) - f) / M, V2, f / m]

    def hit_right(t, y):
        return right - (y[2] - y[0])

    def hit_left(t, y):
        return left + (y[2] - y[0])

    hit_right.terminal = hit_left.terminal = True
    hit_right.direction = hit_left.direction = -1
    out = np.empty(len(t_eval))
    t, y = 0.0, np.array([X_start, 0.0, X_start, 0.0])
    T = t_eval[-1]
    n_imp = 0
    while t < T - 1e-12:
        sol = solve_ivp(rhs, (t, T), y, events=[hit_right, hit_left], method="DOP853", rtol=1e-10, atol=1e-13,
                        dense_output=True)
        sel = (t_eval >= t) & (t_eval <= sol.t[-1])
        out[sel] = sol.sol(t_eval[sel])[0]
        t, y = sol.t[-1], sol.y[:, -1].copy()
        if sol.status == 1:
            V, V2 = y[1], y[3]
            c = chi_of(V - V2)
            P = M * V + m * V2
            y[1] = (P - m * c * (V - V2)) / (M + m)
            y[3] = y[1] + c * (V - V2)
            n_imp += 1
            if abs(y[1] - y[3]) < 1e-7 or n_imp > 100000:
                raise RuntimeError("chatter in the catalogue simulator: choose other parameters")
    return out


def write(tmp_path, name, t, X, rig, damper=None, fs_note=""):
    csv = tmp_path / f"{name}.csv"
    np.savetxt(csv, np.column_stack([t, X]), delimiter=",", header="time_s,displacement_m", comments="", fmt="%.10g")
    sheet = {"primary_mass_kg": rig["M"], "spring_stiffness_N_per_m": rig["k"], "belt_speed_m_per_s": rig["V0"]}
    if damper:
        sheet.update(secondary_mass_kg=damper["m"], clearance_m=damper["d"], restitution=damper["chi"])
    (tmp_path / f"{name}.json").write_text(json.dumps(sheet))
    return csv
