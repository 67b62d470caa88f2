"""An accelerometer's integration (runtime/signal.integrate_acceleration): velocity and displacement from
an acceleration with a sensor's slow drift, against the motion's own, known in closed form.

The motion: a limit cycle 7 % slower than the spring's natural frequency (a damper's) with a second
harmonic; the sensor adds a ramp and a slow sine (a 30 s period, longer than the 10 s recording) of 3 %
of the acceleration's amplitude, as the blind catalogue's accelerometers do. A cubic spline on wide knots
alone takes the drift out but leaks the motion into its fit; with the moving averages one motion period
long, whose zeros fall on the motion's harmonics, what is left must be far below the motion."""
import math

import numpy as np

from impactdamper.runtime.signal import integrate_acceleration, motion_box

FS = 2000.0
OMEGA = 37.0  # rad/s: the spring's natural frequency (the rig sheet's)


def _motion():
    t = np.arange(0.0, 10.0, 1 / FS)
    w = 0.93 * OMEGA
    X = 0.012 * np.cos(w * t) + 0.0012 * np.cos(2 * w * t + 0.3)
    V = -0.012 * w * np.sin(w * t) - 0.0024 * w * np.sin(2 * w * t + 0.3)
    A = -0.012 * w**2 * np.cos(w * t) - 0.0048 * w**2 * np.cos(2 * w * t + 0.3)
    D = 0.03 * np.abs(A).max()
    drift = D * (0.6 * (2 * t / t[-1] - 1) + 0.4 * np.sin(2 * np.pi * t / 30.0 + 1.0))
    return t, X, V, A + drift


def _errors(t, X, V, x, v, period):
    inner = (t - t[0] > 4 * period) & (t[-1] - t > 4 * period)  # diagnose leaves the ends out
    ex = (x - x[inner].mean()) - (X - X[inner].mean())
    return float(np.std((v - V)[inner]) / np.std(V)), float(np.std(ex[inner]) / np.std(X))


def test_moving_average_is_one_motion_period():
    t, X, V, a = _motion()
    period = 2 * math.pi / OMEGA
    box = motion_box(t, a, period)
    assert abs(box / FS - 2 * math.pi / (0.93 * OMEGA)) < 1.5 / FS


def test_moving_average_on_a_short_recording():
    """A recording of a few periods: judged over the whole of it (its spline's exact interior is too short),
    still about one motion period; under three periods, no moving average at all."""
    t, X, V, a = _motion()
    period = 2 * math.pi / OMEGA
    n = int(1.0 * FS)  # 5.5 motion periods
    assert abs(motion_box(t[:n], a[:n], period) / FS / (2 * math.pi / (0.93 * OMEGA)) - 1) < 0.05
    assert motion_box(t[: int(0.4 * FS)], a[: int(0.4 * FS)], period) is None


def test_velocity_and_displacement_from_a_drifting_acceleration():
    t, X, V, a = _motion()
    period = 2 * math.pi / OMEGA
    x, v = integrate_acceleration(t, a, period, motion_box(t, a, period))
    ev, ex = _errors(t, X, V, x, v, period)
    assert ev < 2e-3 and ex < 5e-3, (ev, ex)
    # the spline alone: the displacement wanders by a share of its own size
    x0, v0 = integrate_acceleration(t, a, period)
    ev0, ex0 = _errors(t, X, V, x0, v0, period)
    assert ex0 > 10 * ex, (ex0, ex)
