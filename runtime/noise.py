"""Measurement noise as a process, not one sigma: its level and autocorrelation estimated from a
recording (a local cubic's residual, the spectrum continued below the cubic's band with the shape
measured in it), an accelerometer's noise propagated through the double integration, and the
variance any linear statistic of the samples gets from it. Shared by `identify` and `diagnose`;
runtime/signal.py prepares the samples themselves.

All in SI: sigma in the recording's unit (m, or m/s^2 for an accelerometer's own noise).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.signal import savgol_filter

from .recording import Recording
from .signal import accelerometer_box, integrate_acceleration, integrate_twice, odd, uniform

def acceleration_noise(rec: Recording):
    """The accelerometer's noise, measured on the acceleration, propagated to the displacement."""
    t, a, dt = uniform(rec.time, rec.acceleration)
    period = 2 * math.pi / rec.rig.omega
    return PropagatedNoise(estimate_noise(a, period, dt), t, period, box=accelerometer_box(rec))


def noise_level(x, window=7):
    """Measurement noise sigma from the residual of a local cubic fit (robust)."""
    r = x - savgol_filter(x, window, 3)
    h0 = savgol_filter(np.eye(window)[window // 2], window, 3)[window // 2]  # the fit's weight on its centre
    return 1.4826 * float(np.median(np.abs(r - np.median(r)))) / math.sqrt(max(1e-12, 1 - h0))


# A white share of every sensor's noise, below what a spectrum estimate resolves: without it a
# steep low-pass spectrum makes the whitening of a local fit (impacts.fit_impacts) amplify any
# error at a kink's sample as if no noise could hide it there
WHITE_FLOOR = 1e-2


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
        return float(self.var_columns(np.asarray(w, float)[:, None])[0])

    def var_columns(self, W):
        """var of each column of W (n, m) at once: the variances of m linear statistics."""
        W = np.asarray(W, float)
        v = self.rho[0] * np.einsum("ij,ij->j", W, W)
        for lag in range(1, min(len(self.rho), len(W))):
            v += 2 * self.rho[lag] * np.einsum("ij,ij->j", W[:-lag], W[lag:])
        return np.maximum(v, 1e-300) * self.sigma**2

    def _spectrum(self, m):
        """The autocorrelation's spectrum on a circle of m samples, clipped at zero (an estimated rho,
        cut at its last lag, need not be positive definite)."""
        c = np.zeros(m)
        L = min(len(self.rho), m // 2)
        c[:L] = self.rho[:L]
        c[m - L + 1:] = self.rho[1:L][::-1]
        return np.maximum(np.fft.rfft(c).real, 0.0)

    def sample(self, n, rng):
        """A realization of the noise, n samples (circulant embedding of the autocorrelation)."""
        m = 1 << int(math.ceil(math.log2(2 * n)))
        e = np.fft.irfft(np.sqrt(self._spectrum(m)) * np.fft.rfft(rng.standard_normal(m)), m)[:n]
        return e * self.sigma

    def covariance(self, n, white_floor=WHITE_FLOOR):
        """Covariance (m^2) of n consecutive samples: the autocorrelation made positive definite (its
        spectrum clipped at zero, as `sample` does) plus a white floor of white_floor x sigma^2."""
        from scipy.linalg import toeplitz
        m = 1 << int(math.ceil(math.log2(4 * max(n, len(self.rho)))))
        r = np.fft.irfft(self._spectrum(m), m)[:n]
        return (toeplitz(r) + white_floor * np.eye(n)) * self.sigma**2

    def as_dict(self):
        return {"sigma_m": self.sigma, "kind": self.kind, "correlation_samples": self.tau,
                "quantum_m": self.quantum, "spikes_removed": self.spikes,
                "rho": [float(r) for r in self.rho[:8]], "sigma_is_lower_bound": self.lower_bound}


class PropagatedNoise(NoiseModel):
    """An accelerometer's noise seen in the displacement it is integrated to: realizations of the
    acceleration noise passed through the same double integration and drift removal. Variances of
    linear statistics are measured on those realizations (the integrated noise wanders: no short
    autocorrelation describes it)."""

    def __init__(self, accel: NoiseModel, t, period, realizations=4, seed=0, box=None):
        rng = np.random.default_rng(seed)
        self.accel = accel
        self.t, self.period, self.box = t, period, box  # box: the integration's moving average (signal.motion_box)
        self.samples = [integrate_twice(t, accel.sample(len(t), rng), period, box) for _ in range(realizations)]
        dt = float(t[1] - t[0])
        local = estimate_noise(self.samples[0], 40 * dt, dt)  # its short-scale part, for local fits
        super().__init__(local.sigma, local.rho, 0.0, accel.spikes, lower_bound=accel.lower_bound)

    def var(self, w):
        w = np.asarray(w, float)
        vals = np.concatenate([np.correlate(e, w, "valid") for e in self.samples])
        return float(max(np.mean(vals**2), 1e-300))

    def var_columns(self, W):
        return np.array([self.var(W[:, j]) for j in range(W.shape[1])])

    def sample(self, n, rng):
        return integrate_twice(self.t[:n], self.accel.sample(n, rng), self.period, self.box)

    def sample_with_velocity(self, n, rng):
        """(displacement noise, velocity noise): one realization through both integrals."""
        return integrate_acceleration(self.t[:n], self.accel.sample(n, rng), self.period, self.box)

    @property
    def kind(self):
        return "integrated acceleration noise (" + self.accel.kind + ")"

    def as_dict(self):
        d = super().as_dict()
        d["acceleration_noise_m_per_s2"] = self.accel.sigma
        return d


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
# with the impacts known, a band that starts steeper than this is measured further down, and that band
# must reach the knee: a 2nd-order low-pass's log-log slope is -2 there (blind tune halves: a knee at
# 80 Hz, 0.93 x the band's start, gave slope -2.8 and 0.74 x sigma; tests/test_signal.py: a knee at
# 130 Hz, the cubic's band starting at 141 Hz with slope -2.65, 0.75 x sigma from the cubic alone)
STEEP_BELOW = -2.5
MAX_SHAPE_ERROR = 0.3  # RMS of log-spectrum misfit: above it no shape describes the band, continue flat
MAX_PHI = 0.95  # AR(1) shapes up to this: a larger phi puts most of the variance where nothing is measured


def _ar1_phi_at_knee(fk):
    """The AR(1) coefficient whose spectrum 1 / (1 - 2 phi cos 2 pi f + phi^2) is at half its peak at
    f = fk (cycles per sample): (1 - phi)^2 = 4 phi sin^2(pi fk)."""
    s = math.sin(math.pi * fk)
    return float((1 + 2 * s * s) - 2 * s * math.sqrt(1 + s * s))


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
    # a knee far below the measured band would leave its level undetermined (any lower knee with a
    # higher level fits the same tail): knees from a third of the band's lowest frequency up, for the
    # low-pass and the AR(1) alike (an AR(1)'s half-power frequency is (1 - phi) / (2 pi sqrt(phi)))
    f_lo = float(f[np.argmax(ok)])
    knee_lo = max(0.005, f_lo / 3)
    # (shape, at the family's edge): the largest phi, or a low-pass knee at the lowest allowed
    phis = np.linspace(0.02, min(MAX_PHI, _ar1_phi_at_knee(knee_lo)), 49)
    shapes = [(np.ones_like(f), False)]
    shapes += [(1.0 / (1 - 2 * phi * np.cos(th) + phi**2), phi == phis[-1]) for phi in phis]
    knees = np.geomspace(knee_lo, 0.45, 60)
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


def _shape_below(f, Pn, ok, kinks):
    """(the spectrum's shape continued below the band ok, or None; whether at its family's edge; the
    spectrum's log-log slope where the band starts, or None: steeply falling there, it is a low-pass
    sensor's tail whose knee is hidden under the motion, and the variance below is only bounded from below)."""
    shape, edge = (None, False) if kinks else noise_shape(f, Pn, ok)
    meas = np.flatnonzero(ok & (Pn > 0))[:12]
    slope = (float(np.polyfit(np.log(f[meas]), np.log(Pn[meas]), 1)[0])
             if not kinks and len(meas) >= 4 else None)
    return shape, bool(edge and shape is not None), slope


def _steeper(slope, limit):
    return slope is not None and slope < limit


LONG_DEGREE = 5  # the long fit: a quintic over a fifth of a period follows a flight's motion to ~1e-6 of it
LONG_PERIODS = 0.2


def _residual_spectrum(x, m, degree, exclude, f, need_clear=False):
    """(residual, samples used, noise spectrum measured through the residual of a local polynomial
    (degree, m samples) on the grid f, where that filter passes it (gain > 0.5), the filter's gain):
    the residual's autocovariance over the samples clear of spikes (and of `exclude` by the fit's
    reach), tapered, divided by the filter's gain |1 - S|^2. With too few samples clear of `exclude`:
    (r, None, None, None) if need_clear, else the samples clear of spikes only."""
    g = -savgol_filter(np.eye(m)[m // 2], m, degree)  # the residual's filter, 1 - S, as a kernel
    g[m // 2] += 1.0
    r = x - savgol_filter(x, m, degree)
    s0 = 1.4826 * float(np.median(np.abs(r - np.median(r)))) + 1e-300
    good = np.abs(r) < 4 * s0  # leftover spikes out (and their neighbours)
    if exclude is not None:  # impacts found so far, and their imprint on the fit
        from scipy.ndimage import binary_dilation

        good &= ~binary_dilation(exclude, np.ones(m, bool))
    good &= np.roll(good, 1) & np.roll(good, -1)
    if good.sum() < 10 * m:
        if need_clear:
            return r, None, None, None
        good = np.abs(r) < 4 * s0
    L = 2 * m
    rz = np.where(good, r, 0.0)
    n_pairs = np.array([np.sum(good[: len(r) - lag] & good[lag:]) for lag in range(L + 1)], float)
    cr = np.array([np.dot(rz[: len(r) - lag], rz[lag:]) for lag in range(L + 1)]) / np.maximum(n_pairs, 1)
    lags = np.arange(L + 1)
    taper = 0.5 * (1 + np.cos(np.pi * lags / (L + 1)))
    Pr = np.maximum(np.cos(2 * np.pi * np.outer(f, lags)) @ (cr * taper * np.where(lags > 0, 2.0, 1.0)), 0.0)
    gain = np.abs(np.exp(-2j * np.pi * np.outer(f, np.arange(m))) @ g) ** 2
    ok = gain > 0.5
    return r, good, np.where(ok, Pr / np.maximum(gain, 1e-12), 0.0), gain


def estimate_noise(x, period, dt, spikes=0, exclude=None, kinks=False, long_fit=False):
    """The noise's autocorrelation from the residual of a local cubic fit over a sixteenth of a period
    (the motion's curvature is followed to far below any sensor's noise there), robust to impacts.

    kinks: the signal may hold velocity jumps not in `exclude` (a damper's impacts, before they are
    detected). Their residual falls off like a low-pass sensor's spectrum, so no spectral shape is
    continued below the band then (noise_shape), only its level: an impact taken for noise would raise
    the noise estimate and hide the impacts that would correct it.

    exclude (the impacts, once detected; none at all without a damper): where the cubic's band leaves the
    level below it only a lower bound (or always, with long_fit), the spectrum is also measured further
    down, by a quintic over a fifth of a period on the samples whose fit reaches no impact; a sensor's
    low-pass knee between the two bands is then seen, not guessed (on the blind tune halves' displacement
    recordings, knees at 70-150 Hz had left sigma at 0.2-0.55 of the true one, and only a lower bound).

    The fit's own imprint on the residual, r = (1 - S) e, is inverted: the residual's autocovariance
    is the noise's convolved with the autocorrelation of the filter (1 - S), a linear system in the
    noise's autocovariance over lags 0..2 m (m the cubic's samples)."""
    m = odd(period / 16 / dt, lo=9)
    f = np.linspace(0, 0.5, 257)
    r, good, Pn, gain = _residual_spectrum(x, m, 3, exclude, f)
    # the level from the residuals' median spread (undetected impacts touch a minority of samples),
    # the shape of the spectrum from their products
    level = (1.4826 * float(np.median(np.abs(r[good] - np.median(r[good]))))) ** 2
    # the noise's spectrum where the cubic passes it (_residual_spectrum); below, where the fit takes the
    # noise for motion, the sensor's spectral shape fitted where it is measured (noise_shape), else flat
    ok = gain > 0.5
    shape, edge, slope = _shape_below(f, Pn, ok, kinks)
    steep = _steeper(slope, STEEP)
    if (long_fit or _steeper(slope, STEEP_BELOW) or edge) and exclude is not None:  # (with kinks: no slope, no edge)
        # the cubic's band may leave the level below it a lower bound: measure further down, between impacts
        m_long = odd(LONG_PERIODS * period / dt, lo=m + 2)
        _, good_long, Pn_long, gain_long = _residual_spectrum(x, m_long, LONG_DEGREE, exclude, f, need_clear=True)
        if good_long is not None:
            below = (gain_long > 0.5) & ~ok
            Pn = np.where(below, Pn_long, Pn)
            ok = ok | below
            shape, edge, slope = _shape_below(f, Pn, ok, kinks)
            steep = _steeper(slope, STEEP_BELOW)
    L = 2 * m
    lags = np.arange(L + 1)
    Cos = np.cos(2 * np.pi * np.outer(f, lags))
    first = int(np.argmax(ok))
    Pn[:first] = shape[:first] if shape is not None else Pn[first]
    # back to an autocovariance, scaled so the cubic's residual it implies has the measured spread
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
    return NoiseModel(sigma, rho, q, spikes, lower_bound=bool(steep or edge))


def velocity_noise(sigma_x, n, dt):
    """Standard error of a velocity from a local low-order fit over n samples of noise sigma_x."""
    return sigma_x * math.sqrt(12) / (n**1.5 * dt)
