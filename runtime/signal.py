"""Signal preparation shared by `identify` and `diagnose`: one home for uniform sampling, despiking,
the noise estimate, velocities, test functions and the weak form of eq. (6).

All in SI (seconds, metres): the weak form's coefficients are dimensional (see WeakForm).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.signal import savgol_filter

from .params import InputError
from .recording import Recording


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


def acceleration_noise(rec: Recording):
    """The accelerometer's noise, measured on the acceleration, propagated to the displacement."""
    t, a, dt = uniform(rec.time, rec.acceleration)
    period = 2 * math.pi / rec.rig.omega
    return PropagatedNoise(estimate_noise(a, period, dt), t, period)


def displacement_signal(rec: Recording, command: str):
    """(t, X, dt) on a uniform grid, from the displacement column, or from an accelerometer's.

    An acceleration is integrated twice; the integration constants and the slow random walk of
    integrated noise are a drift the fits absorb in their wandering offset, but the static offset x0
    itself is lost, so the rig sheet must give it."""
    if rec.rig is None:
        raise InputError(f"{rec.path}: {command} needs the rig sheet (primary_mass_kg, spring_stiffness_N_per_m)")
    if rec.displacement is not None:
        return uniform(rec.time, rec.displacement)
    if rec.rig.static_offset_m is None:
        raise InputError(f"{rec.path}: an acceleration-only recording does not fix the static offset x0: "
                         "give static_offset_m on the rig sheet, or record displacement_m")
    t, x, _, dt = _integrated(rec)
    return t, x, dt


def _integrated(rec: Recording):
    t, a, dt = uniform(rec.time, rec.acceleration)
    if not rec.rig.has_damper:  # with a damper, impacts are impulses: no despiker may take them
        a, _ = despike(a, rec.rig.omega, dt)
    x, v = integrate_acceleration(t, a, 2 * math.pi / rec.rig.omega)
    return t, rec.rig.static_offset_m + x, v, dt


def accelerometer_velocity(rec: Recording):
    """The primary's velocity (m/s) on displacement_signal's grid, integrated once from the
    accelerometer (sharp at impacts)."""
    return _integrated(rec)[2]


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


def noise_level(x, window=7):
    """Measurement noise sigma from the residual of a local cubic fit (robust)."""
    r = x - savgol_filter(x, window, 3)
    h0 = savgol_filter(np.eye(window)[window // 2], window, 3)[window // 2]  # the fit's weight on its centre
    return 1.4826 * float(np.median(np.abs(r - np.median(r)))) / math.sqrt(max(1e-12, 1 - h0))


@dataclass
class NoiseModel:
    """Measurement noise as a stationary process: its standard deviation (m) and autocorrelation rho[l]
    (rho[0] = 1; zero beyond the last lag), plus what else the recording shows.

    The variance of any linear statistic w . x of the noise follows from rho (`var`), so every
    threshold and misfit scale holds for band-limited noise as for white."""

    sigma: float
    rho: np.ndarray
    quantum: float = 0.0  # quantization step (m), 0 when the samples are not on a grid
    spikes: int = 0
    # the spectrum still falls steeply where the motion hides it (a sensor's low-pass knee below the
    # measurable band): sigma is then a lower bound, not a measurement (noise_shape)
    lower_bound: bool = False

    @property
    def tau(self):
        """Integrated correlation time in samples (1 for white noise): samples per independent one."""
        return float(max(1.0, 1 + 2 * np.sum(self.rho[1:])))

    @property
    def kind(self):
        return "white" if self.tau < 1.5 else "band-limited"

    def var(self, w):
        """Variance of sum_i w_i e_i."""
        w = np.asarray(w, float)
        v = self.rho[0] * np.dot(w, w)
        for lag in range(1, min(len(self.rho), len(w))):
            v += 2 * self.rho[lag] * np.dot(w[:-lag], w[lag:])
        return float(max(v, 1e-300) * self.sigma**2)

    def sample(self, n, rng):
        """A realization of the noise, n samples (circulant embedding of the autocorrelation)."""
        m = 1 << int(math.ceil(math.log2(2 * n)))
        c = np.zeros(m)
        L = min(len(self.rho), m // 2)
        c[:L] = self.rho[:L]
        c[m - L + 1:] = self.rho[1:L][::-1]
        S = np.maximum(np.fft.rfft(c).real, 0.0)
        e = np.fft.irfft(np.sqrt(S) * np.fft.rfft(rng.standard_normal(m)), m)[:n]
        return e * self.sigma

    def as_dict(self):
        return {"sigma_m": self.sigma, "kind": self.kind, "correlation_samples": self.tau,
                "quantum_m": self.quantum, "spikes_removed": self.spikes,
                "rho": [float(r) for r in self.rho[:8]], "sigma_is_lower_bound": self.lower_bound}


class PropagatedNoise(NoiseModel):
    """An accelerometer's noise seen in the displacement it is integrated to: realizations of the
    acceleration noise passed through the same double integration and drift removal. Variances of
    linear statistics are measured on those realizations (the integrated noise wanders: no short
    autocorrelation describes it)."""

    def __init__(self, accel: NoiseModel, t, period, realizations=4, seed=0):
        rng = np.random.default_rng(seed)
        self.accel = accel
        self.t, self.period = t, period
        self.samples = [integrate_twice(t, accel.sample(len(t), rng), period) for _ in range(realizations)]
        dt = float(t[1] - t[0])
        local = estimate_noise(self.samples[0], 40 * dt, dt)  # its short-scale part, for local fits
        super().__init__(local.sigma, local.rho, 0.0, accel.spikes, lower_bound=accel.lower_bound)

    def var(self, w):
        w = np.asarray(w, float)
        vals = np.concatenate([np.correlate(e, w, "valid") for e in self.samples])
        return float(max(np.mean(vals**2), 1e-300))

    def sample(self, n, rng):
        return integrate_twice(self.t[:n], self.accel.sample(n, rng), self.period)

    def sample_with_velocity(self, n, rng):
        """(displacement noise, velocity noise): one realization through both integrals."""
        return integrate_acceleration(self.t[:n], self.accel.sample(n, rng), self.period)

    @property
    def kind(self):
        return "integrated acceleration noise (" + self.accel.kind + ")"

    def as_dict(self):
        d = super().as_dict()
        d["acceleration_noise_m_per_s2"] = self.accel.sigma
        return d


def _slow_part(t, y, spacing):
    """Least-squares cubic spline of y on knots `spacing` apart: what varies slower than that."""
    from scipy.interpolate import make_lsq_spline

    n = max(1, int((t[-1] - t[0]) / spacing))
    inner = np.linspace(t[0], t[-1], n + 1)[1:-1]
    kn = np.concatenate([[t[0]] * 4, inner, [t[-1]] * 4])
    return make_lsq_spline(t, y, kn, 3)(t)


def integrate_acceleration(t, a, period):
    """(displacement about zero, velocity) from an acceleration: integrated twice, with the slow part
    (a cubic spline on knots sixteen natural periods apart, which passes under a thousandth of the
    motion) taken out of the velocity and of the displacement. A sensor's slow drift and the
    integration constants go with it; the motion's own velocity has no slow part. The velocity is
    the first integral itself: exact across an impact, where a smoothed derivative of the
    displacement would spread the jump over its window."""
    from scipy.integrate import cumulative_trapezoid

    v = cumulative_trapezoid(a - np.mean(a), t, initial=0.0)
    v -= _slow_part(t, v, 16 * period)
    x = cumulative_trapezoid(v, t, initial=0.0)
    return x - _slow_part(t, x, 16 * period), v


def integrate_twice(t, a, period):
    """Displacement (about zero) from an acceleration (integrate_acceleration)."""
    return integrate_acceleration(t, a, period)[0]


def _quantum(x):
    """Step of the grid the samples lie on (an ADC's), or 0."""
    d = np.abs(np.diff(x))
    d = d[d > 0]
    if len(d) < 100:
        return 0.0
    q = float(np.quantile(d, 0.01))
    frac = np.abs(d / q - np.round(d / q))
    return q if np.mean(frac < 0.02) > 0.95 and len(np.unique(np.round(x / q))) < 0.5 * len(x) else 0.0


STEEP = -3.0  # log-log slope of the noise spectrum at the measured band's start: steeper, a hidden knee
MAX_SHAPE_ERROR = 0.3  # RMS of log-spectrum misfit: above it no shape describes the band, continue flat
MAX_PHI = 0.95  # AR(1) shapes up to this: a larger phi puts most of the variance where nothing is measured


def noise_shape(f, Pn, ok):
    """The noise spectrum on f (cycles per sample) from its measured part Pn[ok]: the best, in log
    spectrum, of white, AR(1) (phi <= MAX_PHI) and Butterworth low-pass (orders 1-3, digital:
    bilinear frequency warping), each with a white floor (a quantizer's); None when none fits to
    MAX_SHAPE_ERROR. Sensors are band-limited in these ways (an AR(1) is a first-order analogue
    low-pass sampled); continuing a low-pass's measured tail flat below the band underestimates its
    variance several times. Returns (spectrum or None, whether the best shape lies at the edge of the
    family: its level below the band then is a lower bound)."""
    ok = ok & (Pn > 1e-4 * np.max(Pn[ok]))  # measured, not the floor of rounding
    if ok.sum() < 8:
        return None, False
    y = np.log(Pn[ok])
    th = 2 * np.pi * f
    tan = np.tan(np.minimum(th, np.pi - 1e-9) / 2)
    # (shape, at the family's edge): the largest phi, or a low-pass knee at the lowest allowed
    phis = np.linspace(0.02, MAX_PHI, 49)
    shapes = [(np.ones_like(f), False)]
    shapes += [(1.0 / (1 - 2 * phi * np.cos(th) + phi**2), phi == phis[-1]) for phi in phis]
    # a knee far below the measured band would leave its level undetermined (any lower knee with a
    # higher level fits the same tail): knees from a third of the band's lowest frequency up
    f_lo = float(f[np.argmax(ok)])
    knees = np.geomspace(max(0.005, f_lo / 3), 0.45, 60)
    shapes += [(1.0 / (1 + (tan / math.tan(math.pi * fc)) ** (2 * n)), fc == knees[0]) for n in (1, 2, 3)
               for fc in knees]
    best, best_err, edge = None, MAX_SHAPE_ERROR, False
    for S, at_edge in shapes:
        S = S / S[ok].max()
        for floor in (0.0, 1e-3, 3e-3, 1e-2, 3e-2, 0.1, 0.3):
            ls = np.log(S[ok] + floor)
            c = float(np.mean(y - ls))
            err = float(np.sqrt(np.mean((y - ls - c) ** 2)))
            if err < best_err - 1e-12:
                best, best_err, edge = (S + floor) * math.exp(c), err, at_edge
    return best, edge


def estimate_noise(x, period, dt, max_lag=None, spikes=0, exclude=None, kinks=False):
    """The noise's autocorrelation from the residual of a local cubic fit over a sixteenth of a period
    (the motion's curvature is followed to far below any sensor's noise there), robust to impacts.

    kinks: the signal may hold velocity jumps not in `exclude` (a damper's impacts, before they are
    detected). Their residual falls off like a low-pass sensor's spectrum, so no spectral shape is
    continued below the band then (noise_shape), only its level: an impact taken for noise would raise
    the noise estimate and hide the impacts that would correct it.

    The fit's own imprint on the residual, r = (1 - S) e, is inverted: the residual's autocovariance
    is the noise's convolved with the autocorrelation of the filter (1 - S), a linear system in the
    noise's autocovariance over lags 0..max_lag."""
    m = odd(period / 16 / dt, lo=9)
    g = -savgol_filter(np.eye(m)[m // 2], m, 3)  # the residual's filter, 1 - S, as a kernel
    g[m // 2] += 1.0
    r = x - savgol_filter(x, m, 3)
    s0 = 1.4826 * float(np.median(np.abs(r - np.median(r)))) + 1e-300
    good = np.abs(r) < 4 * s0  # leftover spikes out (and their neighbours)
    if exclude is not None:  # impacts found so far, and their imprint on the fit
        from scipy.ndimage import binary_dilation

        good &= ~binary_dilation(exclude, np.ones(m, bool))
    good &= np.roll(good, 1) & np.roll(good, -1)
    if good.sum() < 10 * m:
        good = np.abs(r) < 4 * s0
    L = int(max_lag or 2 * m)
    rz = np.where(good, r, 0.0)
    n_pairs = np.array([np.sum(good[: len(r) - lag] & good[lag:]) for lag in range(L + 1)], float)
    cr = np.array([np.dot(rz[: len(r) - lag], rz[lag:]) for lag in range(L + 1)]) / np.maximum(n_pairs, 1)
    # the level from the residuals' median spread (undetected impacts touch a minority of samples),
    # the shape of the spectrum from their products
    level = (1.4826 * float(np.median(np.abs(r[good] - np.median(r[good]))))) ** 2
    # spectra on a grid: the residual's (a tapered autocovariance), the filter's gain |1 - S|^2; the
    # noise's is their ratio where the filter passes it; below, where the fit takes the noise for
    # motion, the sensor's spectral shape fitted where it is measured (noise_shape), else flat
    f = np.linspace(0, 0.5, 257)
    lags = np.arange(L + 1)
    taper = 0.5 * (1 + np.cos(np.pi * lags / (L + 1)))
    Cos = np.cos(2 * np.pi * np.outer(f, lags))
    Pr = np.maximum(Cos @ (cr * taper * np.where(lags > 0, 2.0, 1.0)), 0.0)
    gain = np.abs(np.exp(-2j * np.pi * np.outer(f, np.arange(m))) @ g) ** 2
    ok = gain > 0.5
    Pn = np.where(ok, Pr / np.maximum(gain, 1e-12), 0.0)
    first = int(np.argmax(ok))
    shape, edge = (None, False) if kinks else noise_shape(f, Pn, ok)
    # still falling steeply where the band starts (log-log slope under STEEP: a low-pass sensor's tail,
    # its knee hidden under the motion): the variance below cannot be measured, only bounded from below
    meas = np.flatnonzero(ok & (Pn > 0))[:12]
    steep = (not kinks and len(meas) >= 4
             and float(np.polyfit(np.log(f[meas]), np.log(Pn[meas]), 1)[0]) < STEEP)
    Pn[:first] = shape[:first] if shape is not None else Pn[first]
    # back to an autocovariance, scaled so the residual it implies has the measured spread
    df = f[1] - f[0]
    wts = np.full(len(f), 2 * df)
    wts[[0, -1]] = df
    c = (Cos.T @ (Pn * wts))
    c_res = float(np.sum(Pn * gain * wts))
    c *= level / max(c_res, 1e-300)
    sigma = math.sqrt(max(c[0], 1e-300))
    rho = c / c[0]
    se = 2.0 / math.sqrt(max(good.sum(), 1))
    cut = np.flatnonzero(np.abs(rho[1:]) < max(se, 0.02))
    rho = rho[: 1 + (cut[0] if len(cut) else L)]
    q = _quantum(x)
    if q > 0 and sigma < q / math.sqrt(12):  # a quantizer's noise at least, white
        sigma = q / math.sqrt(12)
    return NoiseModel(sigma, rho, q, spikes, lower_bound=bool(steep or (edge and shape is not None)))


def velocity_noise(sigma_x, n, dt):
    """Standard error of a velocity from a local low-order fit over n samples of noise sigma_x."""
    return sigma_x * math.sqrt(12) / (n**1.5 * dt)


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
        span = t[-1] - t[0]
        n_knots = int(min(120, max(2, round(span / (knots or 6 * period)) + 1)))
        knot_t = np.linspace(t[0], t[-1], n_knots)
        self.knot_t = knot_t
        self.spline = None
        if smooth_offset:
            # cubic B-splines: an integrated accelerometer's displacement wanders with a curvature
            # (the sensor's slow drift) that piecewise-linear pieces would leave in the residual
            from scipy.interpolate import BSpline

            kn = np.concatenate([[t[0]] * 3, knot_t, [t[-1]] * 3])
            self.spline = kn
            B = BSpline.design_matrix(np.clip(t, t[0], t[-1]), kn, 3).toarray()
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
        theta = lstsq(A[sel], self.b[sel])
        return theta, (self.b - A @ theta) / self.norm, A

    def offset(self, theta, t):
        if self.spline is not None:
            from scipy.interpolate import BSpline

            return BSpline(self.spline, theta[: self.nh], 3)(np.clip(t, self.t[0], self.t[-1]))
        return np.interp(t, self.knot_t, theta[: self.nh])

    def coefficients(self, theta, x0_fixed=None):
        c2, a1, b1, c1 = theta[self.nh:self.nh + 4]
        if c2 <= 0:
            raise InputError("the fitted X'' coefficient is not positive: the recording does not look like an oscillator")
        w = 1 / math.sqrt(c2)
        x0 = x0_fixed if x0_fixed else float(np.mean(theta[: self.nh]))
        return dict(omega=w, x0=x0, alpha=a1 * w, beta=b1 * x0 * w**2, gamma=c1 * x0**2 * w**3)

