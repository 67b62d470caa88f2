"""Impacts of the primary on the damper's loose mass, in a displacement recording (SI units).

Detection (jumps of the primary's velocity), local impact fits (time, velocity before, jump), the
secondary's flights reconstructed from the wall positions, and the impact law's residuals.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from ..generated import extensions as ext
from .kink_search import background_projection, kink_start, ramp, refine_shift
from .noise import NoiseModel

_NO_WHITENER = np.zeros((1, 1))


@dataclass
class Impacts:
    t: np.ndarray  # s
    wall: np.ndarray  # +1 right, -1 left
    x: np.ndarray  # primary displacement at the impact, m
    v_before: np.ndarray  # primary velocity just before, m/s
    dv: np.ndarray  # primary velocity jump, m/s
    dv_sigma: np.ndarray  # its standard error, m/s
    shape_r: np.ndarray  # residual samples of the local fits, m
    shape_block: np.ndarray
    Tc: float = 0.0
    sigma_x: float = 0.0
    dt: float = 0.0
    t_sigma: np.ndarray | None = None  # standard error of each impact time, s
    x_sigma: np.ndarray | None = None  # standard error of each impact's displacement, m
    law_scale: float = 1.0  # the impact law's noise, calibrated by simulation (baseline._impact_law_scale)
    detection: np.ndarray | None = None  # each impact's index among the detections fit_impacts was given
    shape_chi2: np.ndarray | None = None  # each local fit's chi^2 (fit_impacts(whiten=True) only)
    impact_block: np.ndarray | None = None  # each impact's cross-validation block (as shape_block's)
    shape_at: np.ndarray | None = None  # the sample index of each of shape_r


def jump_filter(N, omega, dt):
    """Weights w (2N+1) with w . x[i-N..i+N] the least-squares velocity jump at sample i (m/s).

    Between impacts the primary follows eq. (6), over a fraction of a period a harmonic motion
    about its centre: background 1, cos(omega s), sin(omega s); a velocity jump dv at s = 0 adds
    dv sin(omega s) / omega for s > 0. Over up to an eighth of a period each side, friction's
    nonlinearity and the slow growth of the amplitude stay below the noise of any sensor (more
    background terms would cost half the sensitivity)."""
    s = np.arange(-N, N + 1) * dt
    ws = omega * s
    V = np.column_stack([np.ones_like(s), np.cos(ws), np.sin(ws), np.where(s > 0, np.sin(ws) / omega, 0.0)])
    nrm = np.linalg.norm(V, axis=0)  # conditioning: the columns are nearly collinear on short windows
    return np.linalg.pinv(V / nrm, rcond=1e-12)[-1] / nrm[-1]


def jump_statistic(x, N, omega, dt, noise):
    """(z, dv): the generalized likelihood ratio of a velocity jump at every sample, as a signed z
    (dv over its standard error with the noise's autocorrelation), and the jump's estimate (m/s)."""
    w = jump_filter(N, omega, dt)
    n = len(x)
    dv = np.zeros(n)
    dv[N:n - N] = np.correlate(x, w, "valid")
    sd = math.sqrt(noise.var(w))
    return dv / sd, dv, sd


def jump_scales(period, dt, n_min=4):
    """One-sided window lengths (samples): T/40 separates close impacts, T/8 lifts faint ones out of
    the noise (a jump's standard error falls as N^-3/2)."""
    out = []
    for frac in (40, 24, 14, 8):
        N = max(n_min, int(round(period / frac / dt)))
        if N not in out:
            out.append(N)
    return out


def velocity_jump_beats_step(y, s, s_jump, omega, background):
    """True when a jump of the velocity at time s_jump explains y(s) better than a step of the
    acceleration alone there (a dry drag reversing on the loose mass's guide, a stick phase's end), on
    top of the `background` columns: both hypotheses have one parameter, so the smaller residual wins."""
    d = np.maximum(s - s_jump, 0.0)
    rss = []
    for col in (np.sin(omega * d) / omega, (1 - np.cos(omega * d)) / omega**2):
        V = np.column_stack([background, col])
        V = V / np.linalg.norm(V, axis=0)
        c, *_ = np.linalg.lstsq(V, y, rcond=None)
        rss.append(float(np.sum((y - V @ c) ** 2)))
    return rss[0] < rss[1]


def _velocity_not_acceleration(x, i, N, omega, dt):
    """velocity_jump_beats_step on the detector's window about sample i (local harmonic background)."""
    s = np.arange(-N, N + 1) * dt
    ws = omega * s
    return velocity_jump_beats_step(x[i - N:i + N + 1], s, 0.0, omega,
                                    np.column_stack([np.ones_like(s), np.cos(ws), np.sin(ws)]))


def glr_threshold(n, N, p_false=0.01):
    """z a pure-noise recording of n samples exceeds with probability p_false (two-sided) at one
    scale: about n / N independent tests."""
    from scipy.stats import norm

    return float(norm.isf(p_false / 2 / max(1.0, n / N)))


def visibility(times, dv, period, dt, noise, n) -> dict:
    """How many of a model's impacts (times in s from the recording's start, primary velocity jumps
    in m/s) this recording's noise lets a velocity-jump test see at all: each jump over its standard
    error on the samples up to its neighbours (at most the detector's longest window each side),
    and the chance that, with the noise added, it passes the detector's threshold at that window.
    Impacts well below it are lost in the noise, whatever the method. `visible` is the expected
    number seen."""
    omega = 2 * math.pi / period
    times, dv = np.asarray(times, float), np.asarray(dv, float)
    keep = np.isfinite(times) & np.isfinite(dv)
    times, dv = times[keep], dv[keep]
    idx = np.round(times / dt).astype(int)
    if len(idx) == 0:
        return {"impacts": 0, "visible": 0, "visible_fraction": float("nan"), "visible_momentum_fraction": float("nan"),
                "median_z": float("nan")}
    big = 10**9
    gaps = np.minimum(np.diff(np.r_[-big, idx]), np.diff(np.r_[idx, big]))
    from scipy.stats import norm

    n_max = jump_scales(period, dt)[-1]
    sd, z, p = {}, [], []
    for g, d in zip(gaps, np.abs(dv)):
        N = int(min(max(g, 4), n_max))
        if N not in sd:
            sd[N] = math.sqrt(noise.var(jump_filter(N, omega, dt)))
        z.append(d / sd[N] if sd[N] > 0 else 0.0)
        p.append(float(norm.sf(glr_threshold(n, N) - z[-1])))  # the chance its noisy z passes the threshold
    seen, p = float(np.sum(p)), np.array(p)
    # by momentum too: a chattering run's many tiny impacts hide little of what the flights exchange
    size = np.abs(dv)
    share = float(np.sum(p * size) / np.sum(size)) if np.sum(size) > 0 else float("nan")
    return {"impacts": int(len(idx)), "visible": int(round(seen)), "visible_fraction": float(seen / len(idx)),
            "visible_momentum_fraction": share, "median_z": float(np.median(z))}


def impulse_width(t, a, times):
    """Median RMS width (samples) of the acceleration pulses at impact times (s): each pulse's samples
    within 4 of the impact, less a line through the samples 5-7 away, weighted by their size. A rigid
    impact sampled as the acceleration's average over each sample interval is one sample (width ~0);
    a contact of duration Tc spreads it over Tc / dt samples."""
    dt = float(t[1] - t[0])
    s = np.arange(-7, 8)
    out, core = np.abs(s) >= 5, np.abs(s) <= 4
    widths = []
    for ti in times:
        i = int(round((ti - t[0]) / dt))
        if i < 7 or i > len(a) - 8:
            continue
        seg = a[i - 7:i + 8]
        r = seg - np.polyval(np.polyfit(s[out], seg[out], 1), s)
        p, sc = np.abs(r[core]), s[core]
        if p.sum() <= 0:
            continue
        m = np.sum(sc * p) / p.sum()
        widths.append(math.sqrt(np.sum((sc - m) ** 2 * p) / p.sum()))
    return float(np.median(widths)) if widths else float("nan")


def detect_impacts(t, x, period, noise, p_false=0.01, scale=1.0):
    """Impacts as velocity jumps of the primary: (sample indices, walls +1/-1, half-width for local fits).

    At each window length a sample is a candidate where |z| is the largest within the window and
    exceeds the threshold for a false alarm in p_false of pure-noise recordings (times `scale`);
    short windows first (they time close impacts), longer ones only add impacts no shorter window
    found nearby. z is not rescaled by its own spread: with 3-4 impacts a period most long windows
    hold one, and the spread is theirs. The price: the local model's error over the longest window
    (friction's nonlinearity, a stick phase) can pass for an impact in recordings far below 0.1 %
    noise; the impact law's trimmed fit then drops it."""
    from scipy.ndimage import maximum_filter1d

    dt = float(t[1] - t[0])
    omega = 2 * math.pi / period
    n = len(x)
    found, signs = [], []
    for N in jump_scales(period, dt):
        if 2 * N + 1 > n // 4:
            break
        z, _, _ = jump_statistic(x, N, omega, dt, noise)
        mag = np.abs(z)
        thr = glr_threshold(n, N) * scale
        cand = np.flatnonzero((mag > thr) & (mag >= maximum_filter1d(mag, 2 * N + 1)))
        cand = cand[(cand > N) & (cand < n - N)]
        for i in cand[np.argsort(-mag[cand])]:
            if (not found or np.min(np.abs(np.array(found) - i)) > N) and _velocity_not_acceleration(x, i, N, omega, dt):
                found.append(int(i))
                signs.append(int(np.sign(z[i])))
    order = np.argsort(found)
    peaks = np.array(found, dtype=int)[order] if found else np.zeros(0, int)
    walls = np.array(signs, dtype=int)[order] if found else np.zeros(0, int)
    return peaks, walls, max(5, int(round(period / 25 / dt)))


@numba.njit(cache=True)
def _contact_ramp(s, Tc, out):
    for i in range(len(s)):
        out[i] = ramp(s[i], Tc)


def contact_departure(t, times, dv, Tc):
    """What a contact of duration Tc adds to a displacement whose velocity jumps by dv at each of `times`
    (s, the kinks' centres): each jump spread over [t_k - Tc/2, t_k + Tc/2] (the candidate's pulse), zero
    outside it. For simulating a contact on the rigid fits (candidates' detection limit)."""
    out = np.zeros_like(t)
    dt = float(t[1] - t[0])
    for tk, d in zip(times, dv):
        lo, hi = np.searchsorted(t, [tk - Tc / 2 - dt, tk + Tc / 2 + dt])
        s = t[lo:hi] - tk
        out[lo:hi] += d * (_ramp(s + Tc / 2, Tc) - _ramp(s, 0.0))
    return out


def _ramp(s, Tc):
    """Displacement response to a unit velocity change at s = 0 spread over a contact of duration Tc.

    The generated kernels hold in any consistent time unit; here seconds. Tc = 0: a kink."""
    if Tc <= 0:
        return np.maximum(s, 0.0)
    out = np.empty_like(s)
    _contact_ramp(s, Tc, out)
    return out


def fit_impacts(t, x, peaks, walls, W, Tc=0.0, noise: NoiseModel | None = None, refine=True, whiten=False):
    """Local fit around each impact: quartic background + dv * ramp(t - t_k; Tc) + an acceleration jump.
    A detection too close to its neighbours for a local fit (2 W samples between the midpoints) is left
    out; `detection` says which of `peaks` each fitted impact is.

    whiten: each window fitted by generalized least squares with the noise's covariance
    (NoiseModel.covariance), and each impact's chi^2 kept in `shape_chi2`: a likelihood that holds for
    band-limited noise too, whose slow wander a smooth pulse would otherwise take up as a contact."""
    from scipy.linalg import cholesky, solve_triangular
    dt = float(t[1] - t[0])
    noise = noise or NoiseModel(1.0, np.ones(1))
    sigma_x = noise.sigma
    factors = {}

    def whitener(n):
        if n not in factors:  # the inverse of the covariance's Cholesky factor: whitened = it @ samples
            L = cholesky(noise.covariance(n), lower=True)
            factors[n] = solve_triangular(L, np.eye(n), lower=True)
        return factors[n]
    chi2, shape_at, impact_blk = [], [], []
    n_side = 2 * W
    res_t, res_w, res_x, res_vb, res_dv, res_sig, shape, shape_blk, res_stau = [], [], [], [], [], [], [], [], []
    res_xsig, res_k = [], []
    span = t[-1] - t[0]
    mids = np.concatenate([[0], (peaks[1:] + peaks[:-1]) // 2, [len(t) - 1]])
    for k, (i, wall) in enumerate(zip(peaks, walls)):
        lo, hi = max(mids[k], i - n_side), min(mids[k + 1], i + n_side)
        if hi - lo < 2 * W:
            continue
        ts, xs = t[lo:hi] - t[i], x[lo:hi]
        if whiten:
            Lw = whitener(len(ts))
            xw = Lw @ xs

        def local(sh):
            tau = kink_start(sh, Tc)
            s = ts - tau
            # the velocity jumps at the impact, and with it the friction force: the acceleration jumps too
            V = np.column_stack([np.ones_like(s), s, s**2, s**3, s**4, _ramp(s, Tc), np.where(s > 0, s**2, 0.0)])
            if whiten:
                Vw = Lw @ V
                coef, *_ = np.linalg.lstsq(Vw, xw, rcond=None)
                return float(np.sum((xw - Vw @ coef) ** 2)), tau, coef, V
            coef, *_ = np.linalg.lstsq(V, xs, rcond=None)
            return float(np.sum((xs - V @ coef) ** 2)), tau, coef, V

        if refine:
            # the kink's time to a small fraction of a sample (compiled: only the columns that move with it)
            r0, Q, QT = background_projection(ts, xw if whiten else xs, Lw if whiten else None)
            sh, curv = refine_shift(ts, r0, Q, QT, Lw if whiten else _NO_WHITENER, whiten, Tc, dt)
            best = local(sh)
            sig_tau = math.sqrt(2 * sigma_x**2 * noise.tau / curv) if curv > 0 else dt  # tau: correlated noise
        else:
            best = local(0.0)
            sig_tau = dt
        rss, tau, coef, V = best
        chi2.append(rss)  # (whitened: a chi^2; else a residual sum of squares, m^2)
        res_t.append(t[i] + tau)
        res_k.append(k)
        res_w.append(wall)
        res_x.append(coef[0])
        res_vb.append(coef[1])
        res_dv.append(coef[5])
        P = np.linalg.pinv(V)
        res_sig.append(math.sqrt(max(noise.var(P[5]), 1e-30)))
        res_xsig.append(math.sqrt(max(noise.var(P[0]), 1e-30)))
        res_stau.append(sig_tau)
        r = xs - V @ coef
        shape.append(r)
        shape_at.append(np.arange(lo, hi))
        impact_blk.append(int((t[i] - t[0]) / span * 8) % 2)
        shape_blk.append(np.full(len(r), impact_blk[-1]))
    cat = (lambda a: np.concatenate(a)) if shape else (lambda a: np.zeros(0))
    return Impacts(np.array(res_t), np.array(res_w), np.array(res_x), np.array(res_vb), np.array(res_dv),
                   np.array(res_sig), cat(shape), cat(shape_blk).astype(int) if shape else np.zeros(0, int), Tc,
                   sigma_x, dt, np.array(res_stau), np.array(res_xsig), detection=np.array(res_k, dtype=int),
                   shape_chi2=np.array(chi2) if whiten else None, shape_at=cat(shape_at).astype(int),
                   impact_block=np.array(impact_blk, dtype=int))


def secondary_flights(imp: Impacts, half_clearance, e=0.0, max_gap=None, t=None, x=None, decel=0.0,
                      clearance_scale=1.0, overshoot=None):
    """Secondary velocity at the start and end of each flight k -> k+1, from the wall positions.

    In the paper's model the secondary flies freely between impacts; with `decel` (m/s^2) a dry drag
    on its guide decelerates it relative to the primary. With `overshoot` = (into, out of) each impact
    (m, per impact), a flight ends that far beyond the wall at the impact's time and the next starts
    that far beyond it (a compliant contact: generated contact_compliance_contact_wall_overshoot). With
    the signal (t, x) given, a flight along which the reconstructed secondary would leave the clearance
    is marked invalid (a missed impact). Returns (v_start, v_end, ok)."""
    hR = half_clearance * clearance_scale + e
    hL = half_clearance * clearance_scale - e
    # where the secondary touches each wall: the generated gaps (linear, so in metres too) at x2 = 0
    right, left = ext.clearance_asymmetry_wall_gaps(imp.x, np.zeros_like(imp.x), half_clearance * clearance_scale, e)
    pos = np.where(imp.wall > 0, right, -left)
    start, end = pos[:-1], pos[1:]
    if overshoot is not None:
        into, out = overshoot
        start, end = start + imp.wall[:-1] * out[:-1], end + imp.wall[1:] * into[1:]
    dtk = np.diff(imp.t)
    acc = decel * imp.wall[:-1]  # leaving the right wall it moves left relative to the primary: drag pushes right
    v0 = (end - start - 0.5 * acc * dtk**2) / dtk
    v1 = v0 + acc * dtk
    ok = np.ones(len(v0), bool) if max_gap is None else dtk < max_gap
    if t is not None:
        idx = np.searchsorted(t, imp.t)
        for k in np.flatnonzero(ok):
            a, b = idx[k] + 1, idx[k + 1] - 1
            if b <= a:
                continue
            sk = t[a:b] - imp.t[k]
            rel = start[k] + v0[k] * sk + 0.5 * acc[k] * sk**2 - x[a:b]
            if np.any(rel > hR + 0.05 * half_clearance) or np.any(rel < -hL - 0.05 * half_clearance):
                ok[k] = False
    return v0, v1, ok


@numba.njit(cache=True)
def _dragged_flights(t_imp, pos, t0, dt, v1, rm, c_nd, mu_nd, x0w, x0w2, out_start, out_end):
    """Secondary flights under guide drag (generated kernel: viscous c_nd, dry mu_nd, units k / omega and
    k x0), each shot to reach the next wall position.

    Integrates y2' = a(y2 - y1(t)) with the primary's measured velocity y1 (samples from t0, step dt),
    semi-implicit steps of dt/2; the start velocity of each flight by secant iterations."""
    n = len(t_imp) - 1
    for k in range(n):
        T = t_imp[k + 1] - t_imp[k]
        target = pos[k + 1] - pos[k]
        steps = max(2, int(T / (0.5 * dt)))
        h = T / steps

        def run(v0):
            x, v = 0.0, v0
            for j in range(steps):
                tj = t_imp[k] + (j + 0.5) * h
                f = (tj - t0) / dt
                i = int(f)
                if i < 0:
                    i = 0
                if i >= len(v1) - 1:
                    i = len(v1) - 2
                fr = f - i
                y1 = v1[i] * (1 - fr) + v1[i + 1] * fr
                a = ext.secondary_friction_secondary_acceleration((v - y1) / x0w, rm, c_nd, mu_nd) * x0w2
                v += h * a
                x += h * v
            return x, v

        va = target / T
        vb = va + 0.01 * (abs(va) + 0.01)
        xa, _ = run(va)
        xb, _ = run(vb)
        for _ in range(30):
            if xb == xa:
                break
            vc = vb - (xb - target) * (vb - va) / (xb - xa)
            va, xa = vb, xb
            vb = vc
            xb, _ = run(vb)
            if abs(xb - target) < 1e-12:
                break
        out_start[k] = vb
        out_end[k] = run(vb)[1]


def impact_law_residuals(imp: Impacts, flights, omega, model="baseline", only=None):
    """Residuals (m) of the impact law at impacts with a reconstructed flight before and after.

    flights: (v_start, v_end, ok) of secondary_flights. model: "baseline" (one restitution) or a function
    of the approach velocities giving the columns of the fit (a restitution curve). only: impact indices
    to use as they are (a nested model is scored on the baseline's impacts); otherwise outliers are trimmed.
    Returns (residuals, sigmas, blocks, fitted parameters, approach velocities, impact indices)."""
    v_start, v_end, ok = flights
    k = np.arange(1, len(imp.t) - 1)
    k = k[ok[k - 1] & ok[k]]
    wv = imp.v_before[k] - v_end[k - 1]  # approach: primary minus secondary before
    dv1 = imp.dv[k]
    dv2 = v_start[k] - v_end[k - 1]
    good = np.abs(wv) > 1e-12
    k, wv, dv1, dv2 = k[good], wv[good], dv1[good], dv2[good]
    if len(k) < 6:
        return None
    if callable(model):  # columns of the secondary's jump from the approach velocities (a restitution curve)
        F2 = model(wv)
    else:
        F2 = wv[:, None]
    # trimmed least squares: a flight across a missed (faint) impact gives an outlier, not a bias
    use = np.ones(len(k), bool) if only is None else np.isin(k, only)
    for _ in range(5 if only is None else 1):
        p, *_ = np.linalg.lstsq(F2[use], dv2[use], rcond=None)
        pred2 = F2 @ p
        q = float(np.dot(-pred2[use], dv1[use]) / max(np.dot(pred2[use], pred2[use]), 1e-300))  # dv1 = -rm dv2
        e = np.abs(dv2 - pred2) + np.abs(dv1 + q * pred2)
        new = e < 5 * 1.4826 * np.median(e[use]) + 1e-300
        if only is not None or (new == use).all():
            break
        use = new
    theta = (p, q)
    k, wv, dv1, dv2, F2 = k[use], wv[use], dv1[use], dv2[use], F2[use]
    p, q = theta
    pred2 = F2 @ p
    r = np.concatenate([(dv1 + q * pred2), (dv2 - pred2)]) / omega
    # the flights' velocities come from the wall positions at impacts k-1, k, k+1: each position's
    # error is the noise and the impact time's error times the relative speed (the time's error at
    # least a third of a sample: below that the local fit's model error dominates)
    def s_pos(j):
        ts = np.maximum(imp.dt / 3, imp.t_sigma[j]) if imp.t_sigma is not None else imp.dt / 3
        sx = imp.x_sigma[j] if imp.x_sigma is not None else imp.sigma_x
        return np.sqrt(sx**2 + (np.abs(wv) * ts) ** 2)

    # both residuals, linear in those positions and in the primary's velocity before (v_end[k-1] =
    # (pos_k - pos_k-1) / dt_prev, v_start[k] = (pos_k+1 - pos_k) / dt_next, approach wv = v_before -
    # v_end[k-1]), propagated with the law's slope a = d pred2 / d wv: the momentum residual carries the
    # flights' error through q a (for an accelerometer, whose jump dv1 is measured far more precisely,
    # that error is nearly all of it)
    a = pred2 / np.where(np.abs(wv) > 1e-12, wv, 1e-12)
    dt_prev, dt_next = imp.t[k] - imp.t[k - 1], imp.t[k + 1] - imp.t[k]
    s_vb = imp.dv_sigma[k] / math.sqrt(2)  # a one-sided velocity's error, the jump's over sqrt 2
    sp_prev, sp_k, sp_next = s_pos(k - 1), s_pos(k), s_pos(k + 1)
    s_dv1 = np.sqrt(imp.dv_sigma[k] ** 2 + (q * a) ** 2 * ((sp_k**2 + sp_prev**2) / dt_prev**2 + s_vb**2))
    s_dv2 = np.sqrt((sp_next / dt_next) ** 2 + (sp_k * (1 / dt_next + (1 - a) / dt_prev)) ** 2
                    + (sp_prev * (1 - a) / dt_prev) ** 2 + (a * s_vb) ** 2)
    sig = np.concatenate([s_dv1, s_dv2]) / omega * imp.law_scale
    span = imp.t[-1] - imp.t[0] + 1e-300
    blk = np.concatenate([((imp.t[k] - imp.t[0]) / span * 8).astype(int) % 2] * 2)
    return r, sig, blk, theta, wv, k

