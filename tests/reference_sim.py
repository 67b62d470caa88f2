"""Test-only reference: solve_ivp with events, its own force law and impact law (not the project's).

Written apart from runtime/ so comparisons are not circular. Tight tolerance; slow; short spans.
"""
import numpy as np
from scipy.integrate import solve_ivp


def reference_run(y0, t_end, alpha, beta, gamma, d0, rm, chi, rtol=1e-12, atol=1e-14, max_step=0.01):
    def f(t, y):
        v = y[1]
        return [v, -y[0] - (alpha * v - beta * v * v + gamma * v**3), y[3], 0.0]

    def right(t, y):
        return d0 - (y[2] - y[0])

    def left(t, y):
        return d0 - (y[0] - y[2])

    right.terminal = left.terminal = True
    right.direction = left.direction = -1
    t, y = 0.0, np.array(y0, float)
    impacts, segs = [], []
    while t < t_end:
        sol = solve_ivp(f, (t, t_end), y, method="DOP853", events=[right, left], rtol=rtol, atol=atol,
                        max_step=max_step, dense_output=True)
        segs.append((sol.t[0], sol.t[-1], sol.sol))
        t, y = sol.t[-1], sol.y[:, -1].copy()
        if sol.status == 1:
            wall = 1 if len(sol.t_events[0]) else -1
            q, w = y[1], y[3]
            # momentum: q + rm w conserved; relative velocity reversed times chi
            y[1] = (q + rm * w - rm * chi * (q - w)) / (1 + rm)
            y[3] = y[1] + chi * (q - w)
            impacts.append((t, wall))
    return impacts, segs


def state_at(segs, t):
    for a, b, s in segs:
        if a <= t <= b:
            return s(t)
    raise ValueError(t)
