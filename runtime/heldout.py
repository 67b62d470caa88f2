"""Held-out one-period prediction error: how well a model fitted on one half of a recording predicts
the other half, one natural period at a time, from the measured state.

The recording is cut at its middle. A model is fitted (weak form of eq. (6), omega refitted) on one
half; on the other half it is restarted from the measured state (X, X') at the start of every
natural period and run for one period; the error is RMS(prediction - measured) over the RMS of the
measured oscillation about each window's mean (the same denominator for every model). Both ways:
trained on the first half and scored on the second, and the reverse.

Models (`MODELS`):
- `baseline`: eq. (6) with a constant static offset x0 (what a fit on the other half can carry over);
- `track_friction` (derivation/extensions.py): the friction level varies along the track,
  delta(s) with s = V t - X the slider's position. Fitted as a piecewise-linear profile in s (knots
  the drive's travel in one natural period apart); in prediction, the level at the slider's current
  position is estimated from the measured past only (the mean residual of the fitted dynamics over
  the last natural period: a whole period, so the dynamics' periodic misfit averages out), so
  nothing of the predicted window is used;
- `track_gradient`: the same with the local gradient along the track fitted too (over that past
  period; it enters as a stiffness, the -delta1 u term); kept to show it does not help.

Caveats: the start velocity comes from a centred Savitzky-Golay filter (a natural period / 8), so
it sees a sixteenth of a period ahead, for every model alike; a prediction that runs away counts
as twice the window's RMS oscillation.

Dimensional inside the fits (m, s); the predictions run non-dimensionally (u = X/x0 - 1, tau = omega
t) through the generated kernels `oscillator.free_flight_rhs` and `extensions.track_friction_force`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from scipy.signal import savgol_filter

from ..generated import extensions as ext
from ..generated import oscillator as osc
from .identify import weak_form_method
from .signal import despike, displacement_signal
from .signal import odd as _odd
from .signal import test_functions as _test_functions
from .params import InputError
from .recording import Recording

SUBSTEPS = 4  # RK4 steps per sample in the predictions, at least (see substeps)
PAST_PERIODS = 1.0  # how much measured past estimates the local friction level
KNOT_PERIODS = 1.0  # profile knots along the track: the drive's travel in this many natural periods


@dataclass
class Signal:
    t: np.ndarray  # s, uniform
    x: np.ndarray  # m, de-spiked
    v: np.ndarray  # m/s, Savitzky-Golay
    dt: float
    omega: float  # rad/s: the recording's own (weak-form fit over the whole recording)
    belt_speed: float  # m/s, from the rig sheet

    @property
    def period(self):
        return 2 * math.pi / self.omega


def signal(rec: Recording, omega=None) -> Signal:
    """The de-spiked displacement, its velocity, and the recording's own omega (weak-form fit unless given)."""
    t, x, dt = displacement_signal(rec, "the held-out check")
    x, _ = despike(x, rec.rig.omega, dt)
    w = omega or weak_form_method(t, x, rec.rig.omega, rec.rig.static_offset_m)[-1]
    v = savgol_filter(x, _odd(2 * math.pi / w / 8 / dt), 3, deriv=1, delta=dt)
    vb = rec.rig.belt_speed_m_per_s
    return Signal(t, x, v, dt, w, float(vb) if vb else float("nan"))


def effective_mass(sig: Signal, k_spring: float, M_sheet: float) -> dict:
    """The mass the measured frequency implies, k / omega^2, with omega fitted (baseline weak form) on
    each half of the recording separately: the value from the whole recording, and as uncertainty the
    halves' spread (half their difference; two estimates, so a rough one)."""
    rows = Rows(sig)
    n = len(sig.t)
    whole = fit(sig, rows, "baseline", 0, n).omega
    halves = [fit(sig, rows, "baseline", *r).omega for r in ((0, n // 2), (n // 2, n))]
    M = k_spring / whole**2
    Mh = [k_spring / w**2 for w in halves]
    dM = 0.5 * abs(Mh[0] - Mh[1])
    return {"effective_mass_kg": M, "effective_mass_sigma_kg": dM, "halves_kg": Mh,
            "ratio_to_sheet": M / M_sheet, "ratio_sigma": dM / M_sheet, "omega_rad_per_s": whole,
            "omega_rig_rad_per_s": math.sqrt(k_spring / M_sheet)}


class Rows:
    """Weak-form rows of eq. (6) at every sample (stride 1): X = offset - c2 X'' - a1 X' + b1 X'^2 - c1 X'^3,
    each side integrated against phi (support half a natural period), divided by int phi."""

    def __init__(self, sig: Signal):
        dt = self.dt = sig.dt
        self.half = max(4, int(round(0.5 * sig.period / 2 / dt)))
        phi, _, ddphi = _test_functions(0, self.half)
        self.phi = phi
        L = self.half * dt
        self.norm = float(np.sum(phi) * dt)
        conv = self.conv
        self.centres = np.arange(self.half, len(sig.t) - self.half)
        self.b = conv(sig.x)
        self.dyn = np.column_stack([-conv(sig.x, ddphi) / L**2, -conv(sig.v), conv(sig.v**2), -conv(sig.v**3)])

    def conv(self, g, kernel=None):
        """int g phi dt / int phi dt at every centre (kernel: another test function)."""
        k = self.phi if kernel is None else kernel
        return np.convolve(g, k[::-1], "valid") * self.dt / self.norm


MAX_KNOTS = 120  # a longer track gets a coarser profile (the stick-slip run: 16 mm in 376 s)


def profile_knots(pos, spacing, lo=None, hi=None):
    """Knots of a piecewise-linear profile along pos (m), `spacing` apart, at most MAX_KNOTS."""
    lo = float(pos.min()) if lo is None else lo
    hi = float(pos.max()) if hi is None else hi
    return np.linspace(lo, hi, int(min(MAX_KNOTS, max(2, math.ceil((hi - lo) / spacing) + 1))))


def hat_columns(pos, knots, phi, dt, centres, half, norm=1.0):
    """int hat_j(pos(t)) phi(t - t_c) dt / norm for every knot j and window centre c.

    Each hat is convolved over its own support only (the profile may have many knots)."""
    cols = np.zeros((len(centres), len(knots)))
    eye = np.eye(len(knots))
    for j in range(len(knots)):
        hat = np.interp(pos, knots, eye[j])
        idx = np.flatnonzero(hat)
        if not len(idx):
            continue
        a, b = max(0, idx[0] - half), min(len(pos), idx[-1] + half + 1)
        sel = (centres - half >= a) & (centres + half < b)
        full = np.convolve(hat[a:b], phi[::-1], "valid") * dt / norm
        cols[sel, j] = full[centres[sel] - half - a]
    return cols


@numba.njit(cache=True)
def predict_window(u0, up0, tau0, n, dtau, alpha, beta, gamma, v_belt, delta0, delta1, s0, sub):
    """u at n samples dtau apart from (u0, up0) at tau0: u'' + u + h(u') + f = 0, f the track term."""
    out = np.empty(n)
    u, up, tau = u0, up0, tau0
    h = dtau / sub
    for i in range(n):
        out[i] = u
        for _ in range(sub):
            a1 = osc.free_flight_rhs(u, up, 0.0, 0.0, alpha, beta, gamma)[1] - ext.track_friction_force(
                u, tau, v_belt, delta0, delta1, s0)
            u2, p2 = u + 0.5 * h * up, up + 0.5 * h * a1
            a2 = osc.free_flight_rhs(u2, p2, 0.0, 0.0, alpha, beta, gamma)[1] - ext.track_friction_force(
                u2, tau + 0.5 * h, v_belt, delta0, delta1, s0)
            u3, p3 = u + 0.5 * h * p2, up + 0.5 * h * a2
            a3 = osc.free_flight_rhs(u3, p3, 0.0, 0.0, alpha, beta, gamma)[1] - ext.track_friction_force(
                u3, tau + 0.5 * h, v_belt, delta0, delta1, s0)
            u4, p4 = u + h * p3, up + h * a3
            a4 = osc.free_flight_rhs(u4, p4, 0.0, 0.0, alpha, beta, gamma)[1] - ext.track_friction_force(
                u4, tau + h, v_belt, delta0, delta1, s0)
            u += h / 6 * (up + 2 * p2 + 2 * p3 + p4)
            up += h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
            tau += h
            if not abs(u) < 1e6:
                u = np.nan
    return out


def substeps(alpha, beta, gamma, up_max, dtau):
    """RK4 steps per sample: at least SUBSTEPS, and enough that the friction's damping rate
    |dh/du'| at twice the recording's largest velocity stays inside RK4's stability region (a fitted
    cubic with a large gamma makes the model stiff)."""
    u = 2 * up_max
    rate = abs(alpha) + 2 * abs(beta) * u + 3 * abs(gamma) * u**2 + 1.0
    return int(max(SUBSTEPS, math.ceil(rate * dtau / 1.5)))


@dataclass
class Fit:
    """A fitted model: dimensional dynamics (c2, a1, b1, c1), reference offset x0, and how the level is found."""

    model: str
    c2: float
    a1: float
    b1: float
    c1: float
    x0: float  # m: the constant offset (baseline) or the profile's mean (track models)
    profile_pos: np.ndarray | None = None  # knots (m along the track or the drive)
    profile: np.ndarray | None = None  # offset level at the knots, m

    @property
    def omega(self):
        return 1 / math.sqrt(self.c2)

    def nondim(self):
        """(omega, alpha, beta, gamma) of eq. (6) about x0."""
        w = self.omega
        return w, self.a1 * w, self.b1 * self.x0 * w**2, self.c1 * self.x0**2 * w**3


MODELS = {  # name -> (level varies along the track?, local gradient?)
    "baseline": (False, False),
    "track_friction": (True, False),
    "track_gradient": (True, True),
}


def position(sig: Signal):
    """The slider's position along the track, V t - X (m, from the recording's start)."""
    return sig.belt_speed * (sig.t - sig.t[0]) - sig.x


def fit(sig: Signal, rows: Rows, model: str, lo: int, hi: int) -> Fit:
    """Fit on samples [lo, hi): rows whose test function lies inside."""
    c = rows.centres
    sel = (c - rows.half >= lo) & (c + rows.half < hi)
    varies = MODELS[model][0]
    if varies and not np.isfinite(sig.belt_speed):
        raise InputError("the track-position model needs belt_speed_m_per_s on the rig sheet")
    if not varies:
        A = np.column_stack([np.ones(len(c)), rows.dyn])
        th = np.linalg.lstsq(A[sel], rows.b[sel], rcond=None)[0]
        return Fit(model, *th[1:], x0=float(th[0]))
    pos = position(sig)
    knots = profile_knots(pos, sig.belt_speed * KNOT_PERIODS * sig.period, *(float(f(pos[lo:hi])) for f in (np.min, np.max)))
    stride = max(1, rows.half // 2)  # the fit needs no more rows than the test functions overlap
    keep = np.flatnonzero(sel)[::stride]
    Hc = hat_columns(pos, knots, rows.phi, rows.dt, c[keep], rows.half, rows.norm)
    A = np.column_stack([Hc, rows.dyn[keep]])
    th = np.linalg.lstsq(A, rows.b[keep], rcond=None)[0]
    nk = len(knots)
    return Fit(model, *th[nk:], x0=float(np.mean(th[:nk])), profile_pos=knots, profile=th[:nk])


def local_level(sig: Signal, rows: Rows, f: Fit, pos: np.ndarray, i0: int, past: int, gradient: bool):
    """(level m, gradient) of the offset at sample i0 from rows whose support ends by i0 (the past only)."""
    c = rows.centres  # consecutive samples from rows.half on: the past rows are one slice
    k1 = i0 - 2 * rows.half + 1  # last row whose support ends by i0
    use = slice(max(0, k1 - past), max(0, k1))
    r = rows.b[use] - rows.dyn[use] @ np.array([f.c2, f.a1, f.b1, f.c1])
    if not gradient:
        return float(np.mean(r)), 0.0
    ds = pos[c[use]] - pos[i0]
    A = np.column_stack([np.ones(len(ds)), ds])
    (L, G), *_ = np.linalg.lstsq(A, r, rcond=None)
    return float(L), float(G)


def score(sig: Signal, rows: Rows, f: Fit, lo: int, hi: int, start_after: int):
    """(sum of squared errors, sum of squared oscillation) of one-period predictions on [lo, hi)."""
    w, alpha, beta, gamma = f.nondim()
    varies, gradient = MODELS[f.model]
    pos = position(sig)
    n = int(round(sig.period / sig.dt))
    past = int(round(PAST_PERIODS * sig.period / sig.dt))
    x0 = f.x0
    vb = sig.belt_speed / (x0 * w)
    sub = substeps(alpha, beta, gamma, float(np.max(np.abs(sig.v))) / (x0 * w), w * sig.dt)
    num = den = 0.0
    windows = 0
    for i0 in range(lo + start_after, hi - n, n):
        L, G = local_level(sig, rows, f, pos, i0, past, gradient) if varies else (x0, 0.0)
        tau0 = w * (sig.t[i0] - sig.t[0])
        u0 = sig.x[i0] / x0 - 1
        s0 = ext.track_friction_track_position(u0, tau0, vb)
        pred = predict_window(u0, sig.v[i0] / (x0 * w), tau0, n, w * sig.dt, alpha, beta, gamma, vb,
                              L / x0 - 1, G, s0, sub)
        seg = sig.x[i0:i0 + n]
        p = x0 * (1 + pred)
        num += float(np.sum((p - seg) ** 2)) if np.all(np.isfinite(p)) else float(np.sum((seg - seg.mean()) ** 2)) * 4
        den += float(np.sum((seg - seg.mean()) ** 2))
        windows += 1
    return num, den, windows


def heldout_error(sig: Signal, model: str, rows: Rows | None = None) -> dict:
    """Held-out one-period prediction error of `model`, both ways: {"first_to_second", "second_to_first"}.

    Every model is scored on the same windows (each starts a past period after its half's start)."""
    rows = rows or Rows(sig)
    n = len(sig.t)
    mid = n // 2
    past = int(round(PAST_PERIODS * sig.period / sig.dt))
    out = {}
    for name, (tr, te) in {"first_to_second": ((0, mid), (mid, n)), "second_to_first": ((mid, n), (0, mid))}.items():
        f = fit(sig, rows, model, *tr)
        num, den, k = score(sig, rows, f, *te, start_after=past)
        out[name] = math.sqrt(num / den) if den > 0 else float("inf")
        out[f"{name}_omega"] = f.omega
        out[f"{name}_windows"] = k
    return out


def compare(rec_or_sig, models=tuple(MODELS)) -> dict:
    """Held-out errors of several models and each one's gain over the baseline, per direction."""
    sig = rec_or_sig if isinstance(rec_or_sig, Signal) else signal(rec_or_sig)
    rows = Rows(sig)
    res = {m: heldout_error(sig, m, rows) for m in models}
    base = res["baseline"]
    for m in models:
        for d in ("first_to_second", "second_to_first"):
            res[m][f"{d}_gain"] = 1 - res[m][d] / base[d]
    return res


def main(argv=None):
    """python -m impactdamper.runtime.heldout REC.csv [REC.json ...]: the held-out table of each."""
    import argparse

    from .recording import load_recording

    p = argparse.ArgumentParser(prog="python -m impactdamper.runtime.heldout",
                                description="held-out one-period prediction error, baseline vs track_friction")
    p.add_argument("recordings", nargs="+", help="REC.csv (its rig sheet REC.json beside it)")
    args = p.parse_args(argv)
    print(f"{'recording':<16} {'model':<15} {'1st->2nd':>9} {'gain':>7} {'2nd->1st':>9} {'gain':>7}")
    for path in args.recordings:
        res = compare(load_recording(path))
        name = path.rsplit("/", 1)[-1].rsplit(".", 1)[0]
        for m, r in res.items():
            print(f"{name:<16} {m:<15} {r['first_to_second']:9.3f} {r['first_to_second_gain'] * 100:6.1f}% "
                  f"{r['second_to_first']:9.3f} {r['second_to_first_gain'] * 100:6.1f}%")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
