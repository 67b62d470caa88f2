"""Signal preparation shared by `identify` and `diagnose`: one home for uniform sampling, despiking,
an accelerometer's integration, velocities, test functions and the weak form of eq. (6); the noise
model is runtime/noise.py.

All in SI (seconds, metres): the weak form's coefficients are dimensional (see WeakForm).
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from scipy.signal import savgol_filter

from .params import InputError
from .recording import Recording

if TYPE_CHECKING:
    from .noise import NoiseModel


def odd(n, lo=5):
    n = max(lo, int(n))
    return n if n % 2 else n + 1


def remove_spikes(x, window, threshold=6.0, passes=8, keep_kinks=False):
    """Replace isolated impulsive samples by interpolation between their neighbours.

    Three tests, any flags a sample:
    - its residual from a Savitzky-Golay cubic (which follows the motion's curvature, unlike a median
      filter) is the largest within a window and stands alone (a spike pulls the fit at its
      neighbours less than at itself; a kink, i.e. an impact, spreads its residual);
    - its second difference is large and its neighbours' are of opposite sign and about half its size:
      the signature of one displaced sample, even right next to an impact;
    - a burst of up to three samples whose residual has fallen to under a third four samples away.
    With keep_kinks (a rig with impacts), a flagged sample that a velocity jump explains better is
    left alone (_spike_not_kink); without impacts the motion has no kink, so one is a glitch too.
    Returns (cleaned x, spike indices).
    """
    from scipy.ndimage import maximum_filter1d

    x = np.array(x, float)
    bad = np.zeros(len(x), bool)
    for _ in range(passes):
        smooth = savgol_filter(x, window, 3)
        r = np.abs(x - smooth)
        sigma = 1.4826 * np.median(r) + 1e-300
        nb = np.maximum(np.roll(r, 1), np.roll(r, -1))
        new = (r > threshold * sigma) & (r >= maximum_filter1d(r, window)) & (r > 1.8 * nb)
        d2 = np.zeros(len(x))
        d2[1:-1] = x[1:-1] - 0.5 * (x[:-2] + x[2:])
        s2 = 1.4826 * np.median(np.abs(d2)) + 1e-300
        left, right = np.roll(d2, 1), np.roll(d2, -1)
        ratio_l = -left / np.where(d2 == 0, 1, d2)
        ratio_r = -right / np.where(d2 == 0, 1, d2)
        lone = (np.abs(d2) > 2 * threshold * s2) & (ratio_l > 0.3) & (ratio_l < 0.7) & (ratio_r > 0.3) & (ratio_r < 0.7)
        # a burst of one to three samples (a sensor's glitch lasts more than one sample): large, and
        # its residual falls off within a few samples (an impact's kink spreads it over the window)
        ring = np.maximum.reduce([np.roll(r, k) for k in (-5, -4, 4, 5)])
        burst = (r > threshold * sigma) & (ring < 0.3 * r) & (r >= maximum_filter1d(r, 5))
        # its other samples are displaced the same way (the fit's pull on a lone spike's neighbours is opposite)
        rs = x - smooth
        for k in (1, -1):
            burst |= np.roll(burst, k) & (rs * np.roll(rs, k) > 0) & (r > 0.4 * np.roll(r, k))
        new = (new | lone | burst) & ~bad
        new[[0, -1]] = False
        if keep_kinks:
            new[np.flatnonzero(new)] = [_spike_not_kink(x, i, window) for i in np.flatnonzero(new)]
        if not new.any():
            break
        bad |= new
        good = ~bad
        x[bad] = np.interp(np.flatnonzero(bad), np.flatnonzero(good), x[good])
    return x, np.flatnonzero(bad)


def _spike_not_kink(x, i, window):
    """True when samples displaced at i (one, two or three, then back) explain the neighbourhood
    better than a jump of the velocity near i (an impact's kink, at a quarter-sample step): both on a
    cubic background. At low noise a kink's residual from a smooth fit is as sharp as a spike's, and
    interpolating over it took a tenth of each velocity jump away (the blind tune half's bc018, 0.1 %
    noise: 332 impact samples flagged)."""
    h = window // 2
    lo, hi = max(0, i - h), min(len(x), i + h + 1)
    s = np.arange(lo, hi, dtype=float) - i
    if len(s) < 8:
        return True
    xs = x[lo:hi]
    B = np.column_stack([np.ones_like(s), s, s**2, s**3]) / np.array([1.0, h, h**2, h**3])

    def rss(col):
        V = np.column_stack([B, col])
        c, *_ = np.linalg.lstsq(V, xs, rcond=None)
        return float(np.sum((xs - V @ c) ** 2))

    spike = min(rss(((s >= a) & (s < a + w)).astype(float)) for w in (1, 2, 3) for a in range(1 - w, 1))
    kink = min(rss(np.maximum(s - s0, 0.0) / h) for s0 in np.arange(-1.5, 1.51, 0.25))
    return spike < kink


def despike(x, omega, dt, keep_kinks=False):
    """remove_spikes with the window every command uses: a sixth of a natural period (>= 7 samples)."""
    return remove_spikes(x, odd(2 * math.pi / omega / 6 / dt, lo=7), keep_kinks=keep_kinks)


def uniform(time, x):
    """Resample onto a uniform grid at the median step (recordings may jitter)."""
    dt = float(np.median(np.diff(time)))
    t = time[0] + dt * np.arange(int(math.floor((time[-1] - time[0]) / dt + 1e-9)) + 1)
    return t, np.interp(t, time, x), dt


def displacement_signal(rec: Recording, command: str):
    """(t, X, dt) on a uniform grid, from the displacement column, or from an accelerometer's
    (accelerometer_signal)."""
    if rec.displacement is not None:
        _needs_sheet(rec, command)
        return uniform(rec.time, rec.displacement)
    t, x, _, _, dt = accelerometer_signal(rec, command)
    return t, x, dt


def accelerometer_signal(rec: Recording, command: str):
    """(t, X, V, a, dt) of an accelerometer's recording on a uniform grid: a as integrated (despiked only
    without a damper: with one, impacts are impulses no despiker may take), V its first integral (sharp
    at impacts), X its second.

    The integration constants and the slow random walk of integrated noise are a drift the fits absorb
    in their wandering offset, but the static offset x0 itself is lost, so the rig sheet must give it."""
    _needs_sheet(rec, command)
    if rec.rig.static_offset_m is None:
        raise InputError(f"{rec.path}: an acceleration-only recording does not fix the static offset x0: "
                         "give static_offset_m on the rig sheet, or record displacement_m")
    t, a, dt = _acceleration(rec)
    x, v = integrate_acceleration(t, a, 2 * math.pi / rec.rig.omega, _box_of(rec, t, a))
    return t, rec.rig.static_offset_m + x, v, a, dt


def _acceleration(rec: Recording):
    t, a, dt = uniform(rec.time, rec.acceleration)
    if not rec.rig.has_damper:
        a, _ = despike(a, rec.rig.omega, dt)
    return t, a, dt


def accelerometer_box(rec: Recording):
    """motion_box of the acceleration accelerometer_signal integrates, on a rig without a damper; None with
    one (its noise's realizations pass through the same filter: noise.acceleration_noise).

    Without a damper the motion is a limit cycle: over one of its periods the velocity averages zero and the
    displacement its centre. Blind tune halves' accelerometers, diagnosed with the averages: the clean ones
    without a damper lose their spring law's spurious gain, 12-27 % -> 0-11 %, and their free flights misfit
    0.80-1.24 -> 0.81-1.06 x noise. Those with a damper misfit more (clean bc090 1.20 -> 3.41, bc2052
    0.77 -> 2.75; of their 34 verdicts 5 right ones lost, 4 to `unexplained`, 1 gained), though against the
    simulator's truth the averages bring their displacement closer too (tune bc026, bc028, bc104: off by
    0.1-2 % of its RMS instead of 11-33 %, the velocity 0.9-1.6 % instead of 1.3-2.1 %): why their misfits
    rise is not known yet, so not with a damper."""
    return None if rec.rig.has_damper else _box_of(rec, *_acceleration(rec)[:2])


def _box_of(rec: Recording, t, a):
    """accelerometer_box given the acceleration `a` on the uniform grid `t` (_acceleration's)."""
    return None if rec.rig.has_damper else motion_box(t, a, 2 * math.pi / rec.rig.omega)


def _needs_sheet(rec: Recording, command: str):
    if rec.rig is None:
        raise InputError(f"{rec.path}: {command} needs the rig sheet (primary_mass_kg, spring_stiffness_N_per_m)")


def test_functions(n, half):
    """phi(s) = (1 - s^2)^4 on [-1, 1] and its first two derivatives w.r.t. s, sampled on 2 half + 1 points."""
    s = np.linspace(-1, 1, 2 * half + 1)
    q = 1 - s**2
    return q**4, -8 * s * q**3, -8 * q**3 + 48 * s**2 * q**2


def hat_basis(t, knot_spacing):
    """Piecewise-linear functions on knots `knot_spacing` apart (at least the two ends): a slow offset."""
    n = max(2, int(round((t[-1] - t[0]) / knot_spacing)) + 1)
    knots = np.linspace(t[0], t[-1], n)
    eye = np.eye(n)
    return np.array([np.interp(t, knots, eye[i]) for i in range(n)])


# --- noise and velocity ----------------------------------------------------------------------
def one_sided_weights(W, dt):
    """Weights giving the derivative at the end point of a quadratic least-squares fit over W+1 samples."""
    s = np.arange(W + 1) * dt
    V = np.column_stack([np.ones_like(s), s, s**2])
    return np.linalg.pinv(V)[1]  # d/ds at s = 0 of the fit over s >= 0


def _slow_part(t, y, spacing):
    """Least-squares cubic spline of y on knots `spacing` apart: what varies slower than that."""
    from scipy.interpolate import make_lsq_spline

    n = max(1, int((t[-1] - t[0]) / spacing))
    inner = np.linspace(t[0], t[-1], n + 1)[1:-1]
    kn = np.concatenate([[t[0]] * 4, inner, [t[-1]] * 4])
    return make_lsq_spline(t, y, kn, 3)(t)


MOTION_BOX_PASSES = 3  # moving averages one motion period long, in cascade (integrate_acceleration)


def motion_box(t, a, period):
    """Samples in one period of the motion an acceleration records: the length of the moving average that
    cancels the motion best in the velocity, searched within 0.7-1.4 natural periods (an impact damper's
    limit cycle runs slower or faster than the spring's natural frequency); None with under 3 samples a
    period or a recording shorter than three of the longest. integrate_acceleration applies a cascade of
    MOTION_BOX_PASSES of them. Shared by the recording's integration and its noise's
    (noise.PropagatedNoise), so both pass through the same filter."""
    from scipy.ndimage import uniform_filter1d

    dt = float(t[1] - t[0])
    v = _velocity_less_spline(t, a, period)
    end = int(4 * period / dt)  # the spline's ends are less exact: judged inside them, on a long enough recording
    inner = slice(end, len(v) - end) if len(v) > 4 * end else slice(None)
    lengths = np.unique(np.round(np.linspace(0.7, 1.4, 141) * period / dt).astype(int))
    if lengths[0] < 3 or len(v) < 3 * lengths[-1]:  # too few samples a period, or too few periods
        return None
    power = [float(np.mean(uniform_filter1d(v, L, mode="nearest")[inner] ** 2)) for L in lengths]
    return int(lengths[int(np.argmin(power))])


def _velocity_less_spline(t, a, period):
    """The acceleration's first integral less its cubic spline on knots sixteen natural periods apart."""
    from scipy.integrate import cumulative_trapezoid

    v = cumulative_trapezoid(a - np.mean(a), t, initial=0.0)
    return v - _slow_part(t, v, 16 * period)


def _boxed(y, box):
    from scipy.ndimage import uniform_filter1d

    for _ in range(MOTION_BOX_PASSES):
        y = uniform_filter1d(y, box, mode="nearest")
    return y


def integrate_acceleration(t, a, period, box=None):
    """(displacement about zero, velocity) from an acceleration: integrated twice, with the slow part
    taken out of the velocity and of the displacement. A sensor's slow drift and the integration
    constants go with it; the motion's own velocity has no slow part. The velocity is the first integral
    itself: exact across an impact, where a smoothed derivative of the displacement would spread the jump
    over its window.

    The slow part is a cubic spline on knots sixteen natural periods apart, then, given `box` (samples in
    one period of the motion: motion_box), what a cascade of moving averages that long keeps of the rest:
    the spline alone leaks the motion into its fit near its knots and ends (blind tune halves'
    accelerometers without a damper: velocity off by 0.6-1 % and displacement by 11-25 % of their RMS, in
    slow waves; with the moving averages, whose zeros fall on the motion's harmonics, 0.02-0.11 % and
    0.04-0.13 %). Only where the motion is a limit cycle (signal.accelerometer_box)."""
    from scipy.integrate import cumulative_trapezoid

    v = _velocity_less_spline(t, a, period)
    if box:
        v -= _boxed(v, box)
    x = cumulative_trapezoid(v, t, initial=0.0)
    x -= _slow_part(t, x, 16 * period)
    if box:
        x -= _boxed(x, box)
    return x, v


def integrate_twice(t, a, period, box=None):
    """Displacement (about zero) from an acceleration (integrate_acceleration)."""
    return integrate_acceleration(t, a, period, box)[0]


def lstsq(A, b):
    """Least squares for tall systems (thousands of windows, some hundred columns): the normal
    equations with columns scaled to unit norm, solved by SVD (ten times faster than a QR of A; the
    precision lost to squaring the condition number is far below the residuals' noise here)."""
    scale = np.linalg.norm(A, axis=0)
    scale[scale == 0] = 1.0
    As = A / scale
    theta = np.linalg.lstsq(As.T @ As, As.T @ b, rcond=1e-13)[0]
    return theta / scale


class WeakForm:
    """Eq. (6) against test functions phi_j: one linear equation per window, in dimensional form

    X = offset(t) - c2 X'' - a1 X' + b1 X'^2 - c1 X'^3 + sum_j theta_j g_j(t),

    c2 = 1/omega^2, (a1, b1, c1) = (alpha/omega, beta/(x0 omega^2), gamma/(x0^2 omega^3)), and g_j the
    dimensional features of a candidate (-x0 df/dp_j). Integrals by convolution with phi.
    """

    def __init__(self, t, x, v, omega, keep_mask=None, support_periods=0.5, knots=None, smooth_offset=False):
        self.t, self.x, self.v, self.dt = t, x, v, float(t[1] - t[0])
        period = 2 * math.pi / omega
        self.half = max(4, int(round(support_periods * period / 2 / self.dt)))
        phi, _, ddphi = test_functions(0, self.half)
        self.phi, self.ddphi = phi, ddphi
        L = self.half * self.dt
        c = np.arange(self.half, len(t) - self.half, max(1, self.half // 2))
        if keep_mask is not None:
            c = c[keep_mask[c]]
        if len(c) < 12:
            raise InputError("too few free-flight windows to fit eq. (6) (the recording is too short or impacts are "
                             "too dense)")
        self.centres = c
        self.norm = float(np.sum(phi) * self.dt)
        self.b = self.conv(x)
        xdd = self.conv(x, ddphi) / L**2
        # the offset's knots span the windows only: beyond them (an integrated recording's ends, left out)
        # a basis function with a sliver of support in the first window is barely determined, and its
        # coefficient ran to 3000 m on the blind tune half's bc2024, the offset with it inside the windows
        t_lo, t_hi = t[c[0] - self.half], t[c[-1] + self.half]
        span = t_hi - t_lo
        n_knots = int(min(120, max(2, round(span / (knots or 6 * period)) + 1)))
        knot_t = np.linspace(t_lo, t_hi, n_knots)
        self.knot_t = knot_t
        self.spline = None
        if smooth_offset:
            # cubic B-splines: an integrated accelerometer's displacement wanders with a curvature
            # (the sensor's slow drift) that piecewise-linear pieces would leave in the residual
            from scipy.interpolate import BSpline

            kn = np.concatenate([[t_lo] * 3, knot_t, [t_hi] * 3])
            self.spline = kn
            B = BSpline.design_matrix(np.clip(t, t_lo, t_hi), kn, 3).toarray()
            n_knots = B.shape[1]
            H = np.column_stack([self.conv(B[:, i]) for i in range(n_knots)])
        else:
            H = np.array([np.interp(t[c], knot_t, np.eye(n_knots)[i]) for i in range(n_knots)]).T * self.norm
        self.hats = H
        self.base = np.column_stack([H, -xdd, -self.conv(v), self.conv(v**2), -self.conv(v**3)])
        self.nh = n_knots
        # noise propagation: the residual is linear in x through phi and phi''
        self.k_lin = (phi - ddphi / (L**2 * omega**2)) * self.dt / self.norm
        self.w_lin = float(np.sqrt(np.sum(self.k_lin**2)))  # per unit white noise
        # cross-validation halves: alternate blocks of two natural periods, so every offset knot has
        # training data on both sides
        self.block = ((t[c] - t[0]) / (2 * period)).astype(int) % 2
        self.prior = None  # rows (P, p) appended to every fit: the friction's prior (set_friction_prior)

    def set_friction_prior(self, mean, sd, row_sigma):
        """Hold the X'-law's coefficients (a1, b1, c1) to `mean` +- `sd` (Gaussian) in every fit.

        A window's residual has spread `row_sigma` (b's units) and the windows overlap four-fold, so the
        data's information on theta is A^T A / (4 row_sigma^2); a prior row of weight 2 row_sigma / sd adds
        1 / sd^2 to it, and the covariance that callers form from the returned A (pinv(A^T A) times four
        times the residual's variance) holds the prior as well."""
        P = np.zeros((3, self.base.shape[1]))
        w = 2.0 * row_sigma / np.asarray(sd, float)
        P[np.arange(3), self.nh + 1 + np.arange(3)] = w
        self.prior = (P, w * np.asarray(mean, float))

    def solve(self, A, b):
        """Least squares of A theta = b with the prior's rows (A's columns beyond the baseline's are free)."""
        return lstsq(*self.with_prior(A, b))

    def with_prior(self, A, b):
        if self.prior is None:
            return A, b
        P, p = self.prior
        P = np.column_stack([P, np.zeros((3, A.shape[1] - P.shape[1]))])
        return np.vstack([A, P]), np.concatenate([b, p])

    def covered(self):
        """Samples some window covers (elsewhere, e.g. an integrated recording's ends, nothing is fitted)."""
        used = np.zeros(len(self.t), bool)
        for c in self.centres:
            used[c - self.half:c + self.half + 1] = True
        return used

    def residual_sigma(self, noise: NoiseModel):
        """Standard deviation (m) of one window's residual due to the measurement noise."""
        return math.sqrt(noise.var(self.k_lin))

    def masked(self, slip):
        """(A, b) with the sliding friction (and offset) active only where `slip` is true: where the mass
        sticks, static friction balances the spring (X'' = 0), so X itself is the friction term there."""
        sl = slip.astype(float)
        L = self.half * self.dt
        xdd = self.conv(self.x, self.ddphi) / L**2
        w_slip = self.conv(sl)
        H = self.hats / self.norm * w_slip[:, None]
        v = self.v
        A = np.column_stack([H, -xdd, -self.conv(v * sl), self.conv(v**2 * sl), -self.conv(v**3 * sl)])
        return A, self.conv(self.x * sl)

    def conv(self, g, kernel=None):
        k = self.phi if kernel is None else kernel
        full = np.convolve(g, k[::-1], "valid") * self.dt
        return full[self.centres - self.half]

    def fit(self, extra=None, rows=None):
        A = self.base if extra is None else np.column_stack([self.base, extra])
        sel = slice(None) if rows is None else rows
        theta = self.solve(A[sel], self.b[sel])
        # (A with the prior's rows: the information callers form from it includes the prior)
        return theta, (self.b - A @ theta) / self.norm, self.with_prior(A, self.b)[0]

    def offset(self, theta, t):
        if self.spline is not None:
            from scipy.interpolate import BSpline

            return BSpline(self.spline, theta[: self.nh], 3)(np.clip(t, self.spline[0], self.spline[-1]))
        return np.interp(t, self.knot_t, theta[: self.nh])

    def coefficients(self, theta, x0_fixed=None):
        c2, a1, b1, c1 = theta[self.nh:self.nh + 4]
        if c2 <= 0:
            raise InputError("the fitted X'' coefficient is not positive: the recording does not look like an oscillator")
        w = 1 / math.sqrt(c2)
        x0 = x0_fixed if x0_fixed else float(np.mean(theta[: self.nh]))
        return dict(omega=w, x0=x0, alpha=a1 * w, beta=b1 * x0 * w**2, gamma=c1 * x0**2 * w**3)

