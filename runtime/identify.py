"""Identify the friction coefficients alpha, beta, gamma of eq. (6) (and x0) from a displacement recording.

In SI, with X the displacement from the unstretched spring, omega = sqrt(k/M) and x = X - x0,
eq. (6) reads

    X''/omega^2 + X = x0 - alpha X'/omega + (beta/x0) X'^2/omega^2 - (gamma/x0^2) X'^3/omega^3,

linear in (x0, alpha, beta/x0, gamma/x0^2): one linear least-squares problem identifies them all.

Two methods:
- `paper`: the paper's section 3: the signal taken at 256 Hz (4096 points over 16 s), backward
  differences for X' and X'', least squares on the equation at every sample.
- `weak_form` (the default estimate): spikes removed (robust local-polynomial residuals), X'
  from a Savitzky-Golay filter, and the equation integrated against smooth compactly supported
  test functions phi_j, so X'' never has to be formed: int X'' phi = int X phi''. The offset may
  drift slowly (a quadratic in time); test functions whose residual is an outlier (a transient
  the model does not describe) are dropped and the fit repeated.

Both are scored by the same fit error: the model restarted from the measured (smoothed) state
at the start of every natural period and run for one period, RMS of (model - measurement) over
the RMS of the measured oscillation.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.signal import savgol_filter

from . import integrator as ig
from .params import InputError
from .recording import Recording
from .signal import WeakForm, despike, displacement_signal, lstsq, odd

PAPER_RATE_HZ = 256.0  # the paper's 4096 points over 16 s
PAPER_SPAN_S = 16.0


@dataclass
class FrictionFit:
    method: str
    alpha: float
    beta: float
    gamma: float
    x0: float  # m
    offset_drift_m: float  # range of the fitted (slowly wandering) offset over the recording, m
    fit_error: float  # relative RMS of one-period predictions
    n_equations: int
    omega: float  # rad/s used for the non-dimensional coefficients (fitted by weak_form unless told not to)

    def as_dict(self):
        return dict(self.__dict__)


# --- the two estimators --------------------------------------------------------------------
def _coefficients(theta, x0_fixed):
    """theta = (offset terms..., alpha, b, c) -> (alpha, beta, gamma, x0, drift)."""
    *off, alpha, b, c = theta
    x0 = x0_fixed if x0_fixed is not None else off[0]
    return alpha, b * x0, c * x0**2, x0


def paper_method(t, x, omega, x0_fixed=None):
    """Backward differences at 256 Hz over the first 16 s, least squares at every sample."""
    dt = float(np.median(np.diff(t)))
    step = max(1, int(round(1.0 / (PAPER_RATE_HZ * dt))))
    ts, xs = t[::step], x[::step]
    ts, xs = ts[ts - ts[0] <= PAPER_SPAN_S], xs[ts - ts[0] <= PAPER_SPAN_S]
    h = float(np.median(np.diff(ts)))
    v = (xs[2:] - xs[1:-1]) / h
    a = (xs[2:] - 2 * xs[1:-1] + xs[:-2]) / h**2
    X = xs[2:]
    lhs = a / omega**2 + X
    w = v / omega
    A = np.column_stack([np.ones_like(X), -w, w**2, -(w**3)])
    if x0_fixed is not None:
        lhs = lhs - x0_fixed
        A = A[:, 1:]
    theta = np.linalg.lstsq(A, lhs, rcond=None)[0]
    if x0_fixed is not None:
        theta = np.concatenate([[x0_fixed], theta])
    alpha, beta, gamma, x0 = _coefficients(theta, x0_fixed)
    return alpha, beta, gamma, x0, np.full(len(t), theta[0]), len(X)


def weak_form_method(t, x, omega, x0_fixed=None, fit_omega=True, drift_periods=6.0, support_periods=0.5,
                     outlier=5.0, integrated=False):
    """Returns (alpha, beta, gamma, x0, offset(t) array, n_equations, omega used).

    In dimensional form, X = offset(t) - X''/omega^2 - (alpha/omega) X' + beta/(x0 omega^2) X'^2
    - gamma/(x0^2 omega^3) X'^3, with offset(t) piecewise linear on knots drift_periods natural
    periods apart (the static friction level, hence x0, may wander along the track). With fit_omega
    the X'' coefficient is fitted too (the rig's M or k may be off). `integrated`: X comes from an
    accelerometer (signal.integrate_twice): a cubic-spline offset on knots two periods apart, and
    the first and last four periods left out (the integration's slow-part fit is least exact there).
    """
    dt = float(np.median(np.diff(t)))
    period = 2 * math.pi / omega
    v = savgol_filter(x, odd(period / 8 / dt), 3, deriv=1, delta=dt)
    try:
        keep = None
        if integrated:
            drift_periods = min(drift_periods, 2.0)
            keep = (t - t[0] > 4 * period) & (t[-1] - t > 4 * period)
        wf = WeakForm(t, x, v, omega, keep_mask=keep, support_periods=support_periods, knots=drift_periods * period,
                      smooth_offset=integrated)
    except InputError:
        raise InputError(f"the recording holds {len(t) * dt:.3g} s; the weak-form fit needs several natural periods "
                         f"({period:.3g} s each)") from None
    A, b, nh = wf.base, wf.b, wf.nh
    if not fit_omega:
        b = b - A[:, nh] / omega**2
        A = np.delete(A, nh, axis=1)
    keep = np.ones(len(b), bool)
    for _ in range(3):  # drop windows the model does not describe (transients, leftover spikes)
        theta = lstsq(A[keep], b[keep])
        r = b - A @ theta
        s = 1.4826 * np.median(np.abs(r[keep])) + 1e-300
        new_keep = np.abs(r) < outlier * s
        if new_keep.sum() < 12 or (new_keep == keep).all():
            break
        keep = new_keep
    if not fit_omega:
        theta = np.insert(theta, nh, 1 / omega**2)
    off = theta[:nh]
    c2, a1, b1, c1 = theta[nh:]
    if c2 <= 0:
        raise InputError("the fitted X'' coefficient is not positive: the recording does not look like an oscillator")
    w = 1 / math.sqrt(c2)
    x0 = x0_fixed if x0_fixed is not None else float(np.mean(off))
    return a1 * w, b1 * x0 * w**2, c1 * x0**2 * w**3, x0, wf.offset(theta, t), int(keep.sum()), w


# --- scoring ------------------------------------------------------------------------------
def one_period_predictions(t, x, offset, omega, alpha, beta, gamma, x0, max_windows=200):
    """(sample indices, predictions) of the model restarted every natural period from the measured
    state, about the fitted (possibly wandering) offset."""
    dt = float(np.median(np.diff(t)))
    period = 2 * math.pi / omega
    n_per = int(round(period / dt))
    v = savgol_filter(x, odd(period / 8 / dt), 3, deriv=1, delta=dt)
    par = np.array([alpha, beta, gamma, 1.0, 0.0, 1.0])
    starts = np.arange(0, len(t) - n_per - 1, n_per)
    if len(starts) > max_windows:
        starts = starts[np.linspace(0, len(starts) - 1, max_windows).astype(int)]
    idx, preds = [], []
    for i in starts:
        u0 = np.array([(x[i] - offset[i]) / x0, v[i] / (x0 * omega), 0.0, 0.0])
        out = ig.integrate(u0, ig.NO_DAMPER, n_per * dt * omega, 0.0, dt * omega, n_per, par, 1e-8, 1e-10, 0.1, 1,
                           20000, 0.0)  # a blown-up prediction stops early
        idx.append(np.arange(i, i + n_per))
        preds.append(offset[i:i + n_per] + x0 * out[0][:, 0])
    return np.concatenate(idx), np.concatenate(preds)


def one_period_error(t, x, offset, omega, alpha, beta, gamma, x0):
    """Relative RMS of one-period predictions: RMS(model - measured) / RMS(measured - offset)."""
    idx, pred = one_period_predictions(t, x, offset, omega, alpha, beta, gamma, x0)
    if not np.all(np.isfinite(pred)):
        return float("inf")
    ref = np.sum((x[idx] - offset[idx]) ** 2)
    return math.sqrt(np.sum((pred - x[idx]) ** 2) / ref) if ref > 0 else float("inf")


def identify(rec: Recording, fit_omega=True) -> dict:
    """Both methods on a recording; the weak-form estimate is the answer."""
    t, x, dt = displacement_signal(rec, "identify")
    omega = rec.rig.omega
    x_clean, spikes = despike(x, omega, dt)
    x0_fixed = rec.rig.static_offset_m
    fits = {}
    # both methods get the de-spiked signal: the comparison is of derivatives and fit, not of cleaning
    try:
        results = {"paper": paper_method(t, x_clean, omega, x0_fixed) + (omega,),
                   "weak_form": weak_form_method(t, x_clean, omega, x0_fixed, fit_omega=fit_omega,
                                                 integrated=rec.displacement is None)}
    except InputError as exc:  # say which recording
        raise InputError(f"{rec.path}: {exc}") from None
    for name, (alpha, beta, gamma, x0, offset, n, w) in results.items():
        score = one_period_error(t, x_clean, offset, w, alpha, beta, gamma, x0) if x0 > 0 else float("inf")
        fits[name] = FrictionFit(name, float(alpha), float(beta), float(gamma), float(x0),
                                 float(offset.max() - offset.min()), score, n, w)
    best = fits["weak_form"]
    out = {"alpha": best.alpha, "beta": best.beta, "gamma": best.gamma, "x0_m": best.x0,
           "x0_from": "rig sheet" if x0_fixed is not None else "fitted offset",
           "methods": {k: f.as_dict() for k, f in fits.items()},
           "spikes_removed": int(len(spikes)), "samples": int(len(t)), "sampling_Hz": 1.0 / dt,
           "omega_rad_per_s": best.omega, "omega_rig_rad_per_s": omega,
           "effective_mass_kg": rec.rig.spring_stiffness_N_per_m / best.omega**2, "measured_half_peak_to_peak_m": 0.5 * float(np.ptp(x_clean[len(x) // 2:])),
           "recording": rec.path, "warnings": list(rec.warnings)}
    for name, f in fits.items():
        if not math.isfinite(f.fit_error):  # say why the table shows inf
            why = ("its static offset came out non-positive" if f.x0 <= 0 else
                   "its model's one-period predictions diverge" + (f" (gamma = {f.gamma:.3g} < 0: at large speeds "
                                                                   "the friction law feeds energy in)" if f.gamma < 0 else ""))
            out["warnings"].append(f"the {name} method's fit error is infinite: {why}")
    if rec.rig.has_damper:
        # identify's model has no impacts: the weak form runs across them and the despiker may take them for spikes
        out["warnings"].append("the rig sheet has an impact damper, but identify fits the primary as a free "
                               "self-excited oscillator across the impacts: its friction law absorbs the damper "
                               f"({len(spikes)} samples removed as spikes may be impacts). For a recording with a "
                               "damper, `impactdamper diagnose` fits between the impacts it detects")
    if abs(best.omega / omega - 1) > 0.05:
        out["warnings"].append(f"the motion's natural frequency is {best.omega / (2 * math.pi):.4g} Hz, the rig sheet's "
                               f"sqrt(k/M) gives {omega / (2 * math.pi):.4g} Hz: M or k on the sheet is off (the fit "
                               f"uses the recording's)")
    if best.alpha < 0 < best.gamma:
        out["predicted_amplitude_m"] = best.x0 * 2 * math.sqrt(-best.alpha / (3 * best.gamma))  # eq. (11)
    if rec.rig.source is not None:
        out["source"] = rec.rig.source
    return out


def model_vs_measurement(rec: Recording, fit: dict, periods=4, fit_omega=True):
    """(t, measured, model) over `periods` natural periods from mid-recording, the model restarted
    each period from the measured state (what fit_error scores)."""
    t, x, dt = displacement_signal(rec, "identify")
    x, _ = despike(x, rec.rig.omega, dt)
    *_, offset, _, w = weak_form_method(t, x, rec.rig.omega, rec.rig.static_offset_m, fit_omega=fit_omega,
                                        integrated=rec.displacement is None)
    n_per = int(round(2 * math.pi / w / dt))
    i0 = (len(t) // 2 // n_per) * n_per
    sl = slice(i0, i0 + periods * n_per)
    idx, pred = one_period_predictions(t[sl], x[sl], offset[sl], w, fit["alpha"], fit["beta"], fit["gamma"], fit["x0_m"])
    return t[sl][idx] - t[i0], x[sl][idx], pred
