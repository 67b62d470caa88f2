"""`impactdamper diagnose`: find the physics the paper's model leaves out, from a recording.

Pipeline (all fits are piece by piece, so the sensitivity of impacting motion never matters):

1. Clean: uniform resampling, impulsive spikes removed (runtime/identify.remove_spikes), a slowly
   wandering offset fitted with the model (piecewise-linear in time).
2. Impacts (rigs with a damper): kinks in X found by one-sided velocity fits; each impact is fitted
   locally (a cubic background plus a velocity jump), which gives its time, the primary's velocity
   before and its jump. The secondary's velocity on each flight is reconstructed from the wall
   positions at consecutive impacts (it flies freely between them in the paper's model).
3. Baseline: the paper's model calibrated to the recording, in three residual groups, all in metres:
     free_flight   eq. (6) integrated against test functions between impacts (force / k);
     impact_shape  the local impact fits (displacement);
     impact_law    momentum and restitution at each impact (velocity error / omega).
   Each group has a noise model propagated from the measured noise level, so a clean recording
   scores chi^2 / n near 1.
4. Mismatch: where the baseline residual exceeds its noise: in time, cycle phase, velocity
   (high speed, near belt speed), displacement, near impacts, and in the residual's spectrum.
5. Candidates (derivation/extensions.py, generated/extensions.py): each refits its group with its
   extra parameters; chosen by BIC with the known noise (Delta BIC > 10), a relative RMS gain, and
   a two-fold blocked cross-validation (fitted on one half of the recording, scored on the other).
6. Verdict: the best accepted candidate, `none` when the baseline fits to within noise, or
   `unexplained` (with a sparse regression of the residual on state features) otherwise.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numba
import numpy as np
from scipy.signal import savgol_filter

from ..derivation.extensions import EFFECT_IDS
from ..generated import extensions as ext
from .identify import _odd, _test_functions, despike, displacement_signal
from .params import InputError
from .recording import Recording
from . import track_friction as _track_friction

DELTA_BIC = 10.0  # strong evidence, with the noise known
MIN_GAIN = 0.10  # relative RMS reduction of the group the effect acts on
MIN_CV_GAIN = 0.05  # the same on data the candidate was not fitted on
MISFIT = {"free_flight": 1.5, "impact_shape": 1.5,
          # the impact law's noise model is the roughest (impact times taken to a third of a sample): on
          # clean catalogue recordings its misfit reaches 1.6, so it needs more before it is a mismatch
          "impact_law": 2.0}
MIN_EXPLAINED = 0.7  # share of the excess misfit an effect must remove to be named
SUPPORT_DAMPER = 0.2
Z_CAP = 30.0  # residual / noise beyond which a residual counts as an outlier (leftover spike), capped  # test-function support (natural periods) with impacts: it must fit between them


# --- numerics shared by the groups ------------------------------------------------------------
def _one_sided_weights(W, dt):
    """Weights giving the derivative at the end point of a quadratic least-squares fit over W+1 samples."""
    s = np.arange(W + 1) * dt
    V = np.column_stack([np.ones_like(s), s, s**2])
    return np.linalg.pinv(V)[1]  # d/ds at s = 0 of the fit over s >= 0


def _noise_level(x, window=7):
    """Measurement noise sigma from the residual of a local cubic fit (robust)."""
    r = x - savgol_filter(x, window, 3)
    h0 = savgol_filter(np.eye(window)[window // 2], window, 3)[window // 2]  # the fit's weight on its centre
    return 1.4826 * float(np.median(np.abs(r - np.median(r)))) / math.sqrt(max(1e-12, 1 - h0))


def _velocity_noise(sigma_x, n, dt):
    """Standard error of a velocity from a local low-order fit over n samples of noise sigma_x."""
    return sigma_x * math.sqrt(12) / (n**1.5 * dt)


@dataclass
class Group:
    """A residual group: residuals (m), their noise sigma (m, per residual), an effective count."""

    name: str
    r: np.ndarray
    sigma: np.ndarray
    n_eff: float
    block: np.ndarray  # time block (0/1) of each residual, for the two-fold cross-validation
    where: dict = field(default_factory=dict)  # per residual: time, phase, u, u' ... for localization

    @property
    def z2(self):
        """Squared residuals over noise, capped at Z_CAP^2: one leftover spike cannot decide a group."""
        return np.minimum((self.r / self.sigma) ** 2, Z_CAP**2)

    @property
    def chi2(self):
        return float(np.sum(self.z2) * self.n_eff / max(1, len(self.r)))

    @property
    def rms(self):
        return float(np.sqrt(np.mean(self.r**2))) if len(self.r) else 0.0

    @property
    def misfit(self):
        """RMS of residual / noise without the worst 2 % (an undetected grazing impact, a leftover spike):
        missing physics shows in many residuals, not in a few."""
        if not len(self.r):
            return 0.0
        z2 = np.sort(self.z2)
        return float(np.sqrt(np.mean(z2[: max(1, int(np.ceil(0.98 * len(z2))))])))


class WeakForm:
    """Eq. (6) against test functions phi_j: one linear equation per window, in dimensional form

    X = offset(t) - c2 X'' - a1 X' + b1 X'^2 - c1 X'^3 + sum_j theta_j g_j(t),

    c2 = 1/omega^2, (a1, b1, c1) = (alpha/omega, beta/(x0 omega^2), gamma/(x0^2 omega^3)), and g_j the
    dimensional features of a candidate (-x0 df/dp_j). Integrals by convolution with phi.
    """

    def __init__(self, t, x, v, omega, keep_mask=None, support_periods=0.5, knots=None):
        self.t, self.x, self.v, self.dt = t, x, v, float(t[1] - t[0])
        period = 2 * math.pi / omega
        self.half = max(4, int(round(support_periods * period / 2 / self.dt)))
        phi, _, ddphi = _test_functions(0, self.half)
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
        H = np.array([np.interp(t[c], knot_t, np.eye(n_knots)[i]) for i in range(n_knots)]).T * self.norm
        self.hats = H
        self.knot_t = knot_t
        self.base = np.column_stack([H, -xdd, -self.conv(v), self.conv(v**2), -self.conv(v**3)])
        self.nh = n_knots
        # noise propagation: the residual is linear in x through phi and phi''
        self.w_lin = np.sqrt(np.sum((phi - ddphi / (L**2 * omega**2)) ** 2)) * self.dt / self.norm
        # cross-validation halves: alternate blocks of two natural periods, so every offset knot has
        # training data on both sides
        self.block = ((t[c] - t[0]) / (2 * period)).astype(int) % 2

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
        theta, *_ = np.linalg.lstsq(A[sel], self.b[sel], rcond=None)
        return theta, (self.b - A @ theta) / self.norm, A

    def offset(self, theta, t):
        return np.interp(t, self.knot_t, theta[: self.nh])

    def coefficients(self, theta, x0_fixed=None):
        c2, a1, b1, c1 = theta[self.nh:self.nh + 4]
        if c2 <= 0:
            raise InputError("the fitted X'' coefficient is not positive: the recording does not look like an oscillator")
        w = 1 / math.sqrt(c2)
        x0 = x0_fixed if x0_fixed else float(np.mean(theta[: self.nh]))
        return dict(omega=w, x0=x0, alpha=a1 * w, beta=b1 * x0 * w**2, gamma=c1 * x0**2 * w**3)


# --- impacts -----------------------------------------------------------------------------------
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


def _jump_statistic(x, W, dt):
    """J[i]: velocity from a quadratic fit over the W samples after i minus that over the W before."""
    wr = _one_sided_weights(W, dt)
    wl = -_one_sided_weights(W, dt)[::-1]  # end-point derivative of a fit over the W+1 samples before
    n = len(x)
    J = np.zeros(n)
    right = np.correlate(x, wr, "valid")  # right[i] uses x[i..i+W]
    left = np.correlate(x, wl, "valid")  # left[i] uses x[i..i+W], the derivative at its end i+W
    J[W:n - W] = right[W:n - W] - left[: n - 2 * W]
    return J


def _peaks(J, W, threshold):
    from scipy.ndimage import maximum_filter1d

    n = len(J)
    sJ = 1.4826 * np.median(np.abs(J[W:n - W])) + 1e-300
    mag = np.abs(J)
    p = np.flatnonzero((mag > threshold * sJ) & (mag >= maximum_filter1d(mag, 2 * W + 1)))
    return p[(p > 2 * W) & (p < n - 2 * W)]


def detect_impacts(t, x, period, sigma_x, threshold=6.0):
    """Impacts as kinks of X: (sample indices, walls +1/-1, half-width for local fits).

    Two jump statistics: short one-sided fits (T/25) separate close impacts, long ones (T/14) lift
    faint impacts out of the noise; an impact is kept from either, once."""
    dt = float(t[1] - t[0])
    Ws, Wl = max(5, int(round(period / 25 / dt))), max(7, int(round(period / 14 / dt)))
    Js, Jl = _jump_statistic(x, Ws, dt), _jump_statistic(x, Wl, dt)
    ps, pl = _peaks(Js, Ws, threshold), _peaks(Jl, Wl, threshold)
    extra = [i for i in ps if len(pl) == 0 or np.min(np.abs(pl - i)) > Ws]
    peaks = np.sort(np.concatenate([pl, np.array(extra, dtype=int)])).astype(int)
    walls = np.where(np.isin(peaks, pl), np.sign(Jl[peaks]), np.sign(Js[peaks])).astype(int)
    return peaks, walls, Ws


@numba.njit(cache=True)
def _contact_ramp(s, Tc, out):
    for i in range(len(s)):
        if s[i] <= 0.0:
            out[i] = 0.0
        elif s[i] <= Tc:
            out[i] = ext.contact_compliance_contact_ramp_during(s[i], Tc)
        else:
            out[i] = ext.contact_compliance_contact_ramp_after(s[i], Tc)


def _ramp(s, Tc):
    """Displacement response to a unit velocity change at s = 0 spread over a contact of duration Tc.

    The generated kernels hold in any consistent time unit; here seconds. Tc = 0: a kink."""
    if Tc <= 0:
        return np.maximum(s, 0.0)
    out = np.empty_like(s)
    _contact_ramp(s, Tc, out)
    return out


def fit_impacts(t, x, peaks, walls, W, Tc=0.0, sigma_x=1.0, refine=True):
    """Local fit around each impact: quartic background + dv * ramp(t - t_k; Tc) + an acceleration jump."""
    dt = float(t[1] - t[0])
    n_side = 2 * W
    res_t, res_w, res_x, res_vb, res_dv, res_sig, shape, shape_blk, res_stau = [], [], [], [], [], [], [], [], []
    span = t[-1] - t[0]
    mids = np.concatenate([[0], (peaks[1:] + peaks[:-1]) // 2, [len(t) - 1]])
    for k, (i, wall) in enumerate(zip(peaks, walls)):
        lo, hi = max(mids[k], i - n_side), min(mids[k + 1], i + n_side)
        if hi - lo < 2 * W:
            continue
        ts, xs = t[lo:hi] - t[i], x[lo:hi]
        def local(sh):
            tau = sh - (Tc / 2 if Tc > 0 else 0.0)  # a symmetric pulse is centred on the kink
            s = ts - tau
            # the velocity jumps at the impact, and with it the friction force: the acceleration jumps too
            V = np.column_stack([np.ones_like(s), s, s**2, s**3, s**4, _ramp(s, Tc), np.where(s > 0, s**2, 0.0)])
            coef, *_ = np.linalg.lstsq(V, xs, rcond=None)
            return float(np.sum((xs - V @ coef) ** 2)), tau, coef, V

        if refine:
            # the kink's time to a small fraction of a sample: a grid, then golden-section search
            grid = np.linspace(-1.5, 1.5, 13) * dt
            j = int(np.argmin([local(sh)[0] for sh in grid]))
            a, b = grid[max(0, j - 1)], grid[min(len(grid) - 1, j + 1)]
            gr = (math.sqrt(5) - 1) / 2
            c1, c2 = b - gr * (b - a), a + gr * (b - a)
            f1, f2 = local(c1)[0], local(c2)[0]
            for _ in range(12):
                if f1 < f2:
                    b, c2, f2 = c2, c1, f1
                    c1 = b - gr * (b - a)
                    f1 = local(c1)[0]
                else:
                    a, c1, f1 = c1, c2, f2
                    c2 = a + gr * (b - a)
                    f2 = local(c2)[0]
            best = local(0.5 * (a + b))
            h = 0.05 * dt
            curv = (local(0.5 * (a + b) + h)[0] - 2 * best[0] + local(0.5 * (a + b) - h)[0]) / h**2
            sig_tau = math.sqrt(2 * sigma_x**2 / curv) if curv > 0 else dt
        else:
            best = local(0.0)
            sig_tau = dt
        rss, tau, coef, V = best
        cov = np.linalg.pinv(V.T @ V) * sigma_x**2
        res_t.append(t[i] + tau)
        res_w.append(wall)
        res_x.append(coef[0])
        res_vb.append(coef[1])
        res_dv.append(coef[5])
        res_sig.append(math.sqrt(max(cov[5, 5], 1e-30)))
        res_stau.append(sig_tau)
        r = xs - V @ coef
        shape.append(r)
        shape_blk.append(np.full(len(r), int((t[i] - t[0]) / span * 8) % 2))
    cat = (lambda a: np.concatenate(a)) if shape else (lambda a: np.zeros(0))
    return Impacts(np.array(res_t), np.array(res_w), np.array(res_x), np.array(res_vb), np.array(res_dv),
                   np.array(res_sig), cat(shape), cat(shape_blk).astype(int) if shape else np.zeros(0, int), Tc,
                   sigma_x, dt, np.array(res_stau))


def secondary_flights(imp: Impacts, half_clearance, e=0.0, max_gap=None, t=None, x=None, decel=0.0,
                      clearance_scale=1.0):
    """Secondary velocity at the start and end of each flight k -> k+1, from the wall positions.

    In the paper's model the secondary flies freely between impacts; with `decel` (m/s^2) a dry drag
    on its guide decelerates it relative to the primary. With the signal (t, x) given, a flight along
    which the reconstructed secondary would leave the clearance is marked invalid (a missed impact).
    Returns (v_start, v_end, ok)."""
    hR = half_clearance * clearance_scale + e
    hL = half_clearance * clearance_scale - e
    pos = imp.x + np.where(imp.wall > 0, hR, -hL)
    dtk = np.diff(imp.t)
    acc = decel * imp.wall[:-1]  # leaving the right wall it moves left relative to the primary: drag pushes right
    v0 = (np.diff(pos) - 0.5 * acc * dtk**2) / dtk
    v1 = v0 + acc * dtk
    ok = np.ones(len(v0), bool) if max_gap is None else dtk < max_gap
    if t is not None:
        idx = np.searchsorted(t, imp.t)
        for k in np.flatnonzero(ok):
            a, b = idx[k] + 1, idx[k + 1] - 1
            if b <= a:
                continue
            sk = t[a:b] - imp.t[k]
            rel = pos[k] + v0[k] * sk + 0.5 * acc[k] * sk**2 - x[a:b]
            if np.any(rel > hR + 0.05 * half_clearance) or np.any(rel < -hL - 0.05 * half_clearance):
                ok[k] = False
    return v0, v1, ok


@numba.njit(cache=True)
def _dragged_flights(t_imp, pos, t0, dt, v1, rm, mu_nd, x0w, x0w2, out_start, out_end):
    """Secondary flights under guide drag (generated kernel), each shot to reach the next wall position.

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
                a = ext.secondary_friction_secondary_acceleration((v - y1) / x0w, rm, 0.0, mu_nd) * x0w2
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

    flights: (v_start, v_end, ok) of secondary_flights. only: impact indices to use as they are (a
    nested model is scored on the baseline's impacts); otherwise outliers are trimmed.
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
    if model == "baseline":
        F2 = wv[:, None]
    else:  # restitution falling with impact speed
        F2 = np.column_stack([wv, -np.abs(wv) * wv])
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
    s_dv1 = imp.dv_sigma[k]
    # the flights' velocities come from the wall positions at the impacts: their error is the noise and
    # the impact time's error (a third of a sample) times the relative speed
    dts = imp.dt / 3  # (the local fits' own time errors, imp.t_sigma, are smaller: model error dominates)
    sx = np.sqrt(imp.sigma_x**2 + (np.abs(wv) * dts) ** 2)
    dt_prev, dt_next = imp.t[k] - imp.t[k - 1], imp.t[k + 1] - imp.t[k]
    s_dv2 = sx * np.sqrt(2 / dt_prev**2 + 2 / dt_next**2)
    sig = np.concatenate([s_dv1, s_dv2]) / omega
    span = imp.t[-1] - imp.t[0] + 1e-300
    blk = np.concatenate([((imp.t[k] - imp.t[0]) / span * 8).astype(int) % 2] * 2)
    return r, sig, blk, theta, wv, k


# --- the diagnosis ---------------------------------------------------------------------------
@dataclass
class Ctx:
    rec: Recording
    t: np.ndarray
    x: np.ndarray
    v: np.ndarray
    dt: float
    sigma_x: float
    omega_rig: float
    x0_fixed: float | None
    wf: WeakForm
    theta: np.ndarray
    coef: dict
    offset: np.ndarray
    imp: Impacts | None
    v2_samples: np.ndarray | None  # reconstructed secondary velocity at every sample (nan where unknown)
    half_clearance: float | None
    rm: float
    groups: dict
    spikes: int
    il: tuple | None = None
    detected: tuple | None = None  # (peaks, walls, half-width) of detect_impacts

    def flights(self, imp=None, **kw):
        """secondary_flights of `imp` (default: the baseline's impacts), checked against the signal."""
        return secondary_flights(self.imp if imp is None else imp, self.half_clearance,
                                 max_gap=3 * 2 * math.pi / self.omega_rig, t=self.t, x=self.x, **kw)


def _phase(t, x, omega):
    from scipy.signal import hilbert

    xc = x - savgol_filter(x, _odd(4 * 2 * math.pi / omega / (t[1] - t[0])), 1)
    return np.angle(hilbert(xc))


def _free_flight_group(ctx_wf, theta_res, sigma_x):
    wf = ctx_wf
    r = theta_res
    sig = np.full(len(r), sigma_x * wf.w_lin)
    n_eff = len(r) / 4.0  # windows overlap four-fold
    return Group("free_flight", r, sig, n_eff, wf.block)


def build_context(rec: Recording, log=lambda m: None) -> Ctx:
    t, x, dt = displacement_signal(rec, "diagnose")
    omega_rig = rec.rig.omega
    period = 2 * math.pi / omega_rig
    x, spikes = despike(x, omega_rig, dt)
    sigma_x = max(_noise_level(x), 1e-15)
    v = savgol_filter(x, _odd(period / 8 / dt), 3, deriv=1, delta=dt)
    imp, keep, v2s, half, rm, detected, flights = None, None, None, None, 0.0, None, None
    if rec.rig.has_damper:
        half = rec.rig.clearance_m / 2
        rm = rec.rig.secondary_mass_kg / rec.rig.primary_mass_kg
        peaks, walls, W = detected = detect_impacts(t, x, period, sigma_x)
        log(f"{len(peaks)} impacts detected")
        if len(peaks) >= 8:
            imp = fit_impacts(t, x, peaks, walls, W, sigma_x=sigma_x)
            # free-flight windows must not contain an impact, even a faint one (a lower threshold)
            faint, _, _ = detect_impacts(t, x, period, sigma_x, threshold=4.0)
            wf_half = max(4, int(round(SUPPORT_DAMPER * period / 2 / dt)))
            near = np.zeros(len(t), bool)
            for i in faint:
                near[max(0, i - wf_half - W):i + wf_half + W] = True
            keep = ~near
            flights = secondary_flights(imp, half, max_gap=3 * period, t=t, x=x)
            v2, _, ok = flights
            v2s = np.full(len(t), np.nan)
            idx = np.searchsorted(t, imp.t)
            for kk in range(len(v2)):
                if ok[kk]:
                    v2s[idx[kk]:idx[kk + 1]] = v2[kk]
    wf = WeakForm(t, x, v, omega_rig, keep_mask=keep, support_periods=SUPPORT_DAMPER if imp is not None else 0.5)
    theta, r, _ = wf.fit()
    coef = wf.coefficients(theta, rec.rig.static_offset_m)
    offset = wf.offset(theta, t)
    groups = {"free_flight": _free_flight_group(wf, r, sigma_x)}
    ctx = Ctx(rec, t, x, v, dt, sigma_x, omega_rig, rec.rig.static_offset_m, wf, theta, coef, offset, imp, v2s, half,
              rm, groups, int(len(spikes)), detected=detected)
    if imp is not None:
        groups["impact_shape"] = Group("impact_shape", imp.shape_r, np.full(len(imp.shape_r), sigma_x),
                                       len(imp.shape_r) / 2.0, imp.shape_block)
        il = impact_law_residuals(imp, flights, coef["omega"])
        if il is not None:
            ctx.il = il
            groups["impact_law"] = Group("impact_law", il[0], il[1], len(il[0]), il[2])
    return ctx


# --- candidates: each returns the refitted group, its parameters and how to cross-validate -------
def _ff_features(ctx: Ctx, name):
    """Dimensional feature columns (-x0 df/dp) of a free-flight effect, on the weak-form windows."""
    x0, w = ctx.coef["x0"], ctx.coef["omega"]
    u = (ctx.x - ctx.offset) / x0
    up = ctx.v / (x0 * w)
    rel = np.zeros_like(u) if ctx.v2_samples is None else np.nan_to_num((ctx.v2_samples - ctx.v) / (x0 * w))
    fn = getattr(ext, f"{name}_features")
    feats = np.array([fn(a, b, c) for a, b, c in zip(u, up, rel)]) if len(u) < 20000 else _vector_features(name, u, up, rel)
    return np.column_stack([ctx.wf.conv(-x0 * feats[:, j]) for j in range(feats.shape[1])])


def _vector_features(name, u, up, rel):
    import numba

    fn = getattr(ext, f"{name}_features")

    @numba.njit
    def loop(u, up, rel):
        n0 = len(fn(u[0], up[0], rel[0]))
        out = np.empty((len(u), n0))
        for i in range(len(u)):
            r = fn(u[i], up[i], rel[i])
            for j in range(n0):
                out[i, j] = r[j]
        return out

    return loop(u, up, rel)


def _cv_gain_regression(wf, extra):
    """Two-fold blocked CV: fit on one half of the windows, residual on the other, both ways."""
    gains = []
    for b in (0, 1):
        tr, te = wf.block != b, wf.block == b
        _, r_base, _ = wf.fit(rows=tr)
        _, r_c, _ = wf.fit(extra, rows=tr)
        rb, rc = np.sqrt(np.mean(r_base[te] ** 2)), np.sqrt(np.mean(r_c[te] ** 2))
        gains.append(1 - rc / rb)
    return float(np.mean(gains))


def candidate_free_flight(ctx: Ctx, name, param_names, needs_damper=False):
    if needs_damper and ctx.v2_samples is None:
        return None
    extra = _ff_features(ctx, name)
    theta, r, A = ctx.wf.fit(extra)
    g0 = ctx.groups["free_flight"]
    g = Group("free_flight", r, g0.sigma, g0.n_eff, g0.block)
    # parameter uncertainties from the least-squares covariance, residual variance as measured
    cov = np.linalg.pinv(A.T @ A) * np.mean((r * ctx.wf.norm) ** 2) * 4  # four-fold window overlap
    k = extra.shape[1]
    vals = theta[-k:]
    errs = np.sqrt(np.abs(np.diag(cov)[-k:]))
    return dict(group=g, k=k, params=dict(zip(param_names, vals)), errors=dict(zip(param_names, errs)),
                cv_gain=_cv_gain_regression(ctx.wf, extra))


def candidate_restitution(ctx: Ctx):
    if ctx.il is None:
        return None
    imp = ctx.imp
    res = impact_law_residuals(imp, ctx.flights(), ctx.coef["omega"], model="velocity", only=ctx.il[5])
    r, sig, blk, (p, q), wv, _ = res
    rm = q
    chi0, chi1 = p[0] * (1 + rm) - 1, p[1] * (1 + rm)
    # CV: fit on one block, score on the other
    gains = []
    for b in (0, 1):
        tr = blk[: len(blk) // 2] != b
        F = np.column_stack([wv, -np.abs(wv) * wv])
        dv2 = (r[len(r) // 2:] * ctx.coef["omega"]) + F @ p  # measured dv2
        p_tr, *_ = np.linalg.lstsq(F[tr], dv2[tr], rcond=None)
        p_b, *_ = np.linalg.lstsq(F[tr][:, :1], dv2[tr], rcond=None)
        te = ~tr
        e_c = np.sqrt(np.mean((dv2[te] - F[te] @ p_tr) ** 2))
        e_b = np.sqrt(np.mean((dv2[te] - F[te][:, :1] @ p_b) ** 2))
        gains.append(1 - e_c / e_b if e_b > 0 else 0.0)
    se = math.sqrt(max(float(np.mean(r[len(r) // 2:] ** 2)), 1e-300)) * ctx.coef["omega"]
    F = np.column_stack([wv, -np.abs(wv) * wv])
    cov = np.linalg.pinv(F.T @ F) * se**2
    return dict(group=Group("impact_law", r, sig, len(r), blk), k=1,
                params={"chi0": chi0, "chi1 (per m/s)": chi1, "rm": rm},
                errors={"chi0": math.sqrt(cov[0, 0]) * (1 + rm), "chi1 (per m/s)": math.sqrt(cov[1, 1]) * (1 + rm),
                        "rm": float("nan")}, cv_gain=float(np.mean(gains)))


def _impact_law_scan(ctx: Ctx, lo, hi, flights_of, imp=None):
    """Minimise the impact-law chi^2 over one parameter q of the secondary's reconstruction.

    Returns (q, refitted group, q's standard error, cross-validated gain)."""
    from scipy.optimize import minimize_scalar

    omega = ctx.coef["omega"]
    imp = ctx.imp if imp is None else imp

    def chi2(q, blk=None):
        res = impact_law_residuals(imp, flights_of(q), omega)
        if res is None:
            return 1e300, None
        sel = slice(None) if blk is None else res[2] == blk
        return float(np.sum((res[0][sel] / res[1][sel]) ** 2)), res

    grid = np.linspace(lo, hi, 21)
    vals = [chi2(q)[0] for q in grid]
    j = int(np.argmin(vals))
    opt = minimize_scalar(lambda q: chi2(q)[0], bounds=(grid[max(0, j - 1)], grid[min(20, j + 1)]), method="bounded")
    q = float(opt.x)
    c0, res = chi2(q)
    h = (hi - lo) * 1e-3
    curv = (chi2(q + h)[0] - 2 * c0 + chi2(q - h)[0]) / h**2
    err = math.sqrt(2 / curv) if curv > 0 else float("nan")
    gains = []
    for b in (0, 1):
        vb = [chi2(qq, 1 - b)[0] for qq in grid]
        qb = float(grid[int(np.argmin(vb))])
        base = chi2(0.0 if lo <= 0.0 <= hi else 1.0, b)[0]
        gains.append(1 - math.sqrt(chi2(qb, b)[0] / max(base, 1e-300)))
    return q, Group("impact_law", res[0], res[1], len(res[0]), res[2]), err, float(np.mean(gains))


def candidate_asymmetry(ctx: Ctx):
    """Wall distances from the secondary's flights. A common shift of both walls leaves every flight
    unchanged, so only their sum (the clearance) is identifiable; a sum that differs from the rig
    sheet's is the observable part of walls that are not where the sheet puts them."""
    if ctx.il is None:
        return None
    q, g, err, cv = _impact_law_scan(ctx, 0.7, 1.3, lambda scale: ctx.flights(clearance_scale=scale))
    # the baseline is scale 1: the scan's CV baseline must be scale 1 too
    d = 2 * ctx.half_clearance
    return dict(group=g, k=1, params={"clearance_m": q * d, "clearance_over_sheet": q},
                errors={"clearance_m": err * d, "clearance_over_sheet": err}, cv_gain=cv)


def candidate_secondary_friction(ctx: Ctx):
    """Dry drag on the secondary's guide: its flights decelerate (mu g) relative to the primary."""
    if ctx.il is None:
        return None
    rig = ctx.rec.rig
    to_nd = rig.secondary_mass_kg * 9.81 / (rig.spring_stiffness_N_per_m * ctx.coef["x0"])
    x0w = ctx.coef["x0"] * ctx.coef["omega"]
    base = ctx.flights()
    pos = ctx.imp.x + np.where(ctx.imp.wall > 0, ctx.half_clearance, -ctx.half_clearance)

    def flights(mu):
        # the drag depends on the secondary's velocity relative to the primary's, which changes along a
        # flight (and can make the secondary ride with the guide): each flight is integrated and shot
        vs, ve = np.empty(len(pos) - 1), np.empty(len(pos) - 1)
        _dragged_flights(ctx.imp.t, pos, ctx.t[0], ctx.dt, ctx.v, ctx.rm, mu * to_nd, x0w,
                         x0w * ctx.coef["omega"], vs, ve)
        return vs, ve, base[2]

    q, g, err, cv = _impact_law_scan(ctx, 0.0, 1.0, flights)
    params, errors = {"mu": q, "mu_drag": q * to_nd}, {"mu": err, "mu_drag": err * to_nd}
    groups = {"impact_law": g}
    # the guide is part of the primary: between impacts it feels the reaction of the same drag
    ff = candidate_free_flight(ctx, "secondary_friction", ("c_drag", "mu_drag"), True)
    if ff is not None:
        groups["free_flight"] = ff["group"]
        params.update({"c_drag (free flight)": ff["params"]["c_drag"], "mu_drag (free flight)": ff["params"]["mu_drag"]})
        errors.update({"c_drag (free flight)": ff["errors"]["c_drag"], "mu_drag (free flight)": ff["errors"]["mu_drag"]})
    return dict(groups=groups, k=3 if ff is not None else 1, params=params, errors=errors, cv_gain=cv)


def candidate_compliance(ctx: Ctx):
    if ctx.imp is None:
        return None
    peaks, walls, W = ctx.detected

    def shape(Tc):
        return fit_impacts(ctx.t, ctx.x, peaks, walls, W, Tc=Tc, sigma_x=ctx.sigma_x)

    # residual sums per cross-validation block on a grid of contact durations, then a finer grid
    # around the best: each fit of all impacts is the costly part, so each Tc is fitted once
    def block_rss(Tc):
        im = shape(Tc)
        return np.array([np.sum(im.shape_r[im.shape_block == b] ** 2) for b in (0, 1)]), im

    grid = list(np.linspace(0, 2.5 * W * ctx.dt, 11))
    table = {T: block_rss(T)[0] for T in grid}
    j = int(np.argmin([table[T].sum() for T in grid]))
    step = grid[1] - grid[0]
    for T in np.linspace(max(0.0, grid[j] - step), grid[j] + step, 7):
        if T not in table:
            table[T] = block_rss(T)[0]
    Ts = sorted(table)
    Tc = min(Ts, key=lambda T: table[T].sum())
    gains = []
    for b in (0, 1):
        T_b = min(Ts, key=lambda T: table[T][1 - b])  # fitted on the other block
        gains.append(1 - math.sqrt(table[T_b][b] / max(table[0.0][b], 1e-300)))
    _, im = block_rss(Tc)
    g0 = ctx.groups["impact_shape"]
    groups = {"impact_shape": Group("impact_shape", im.shape_r, np.full(len(im.shape_r), ctx.sigma_x), g0.n_eff,
                                    im.shape_block)}
    params = {"Tc_s": Tc, "Tc_nondim": Tc * ctx.coef["omega"]}
    errors = {"Tc_s": ctx.dt / 2, "Tc_nondim": ctx.dt / 2 * ctx.coef["omega"]}
    if ctx.il is not None:
        # a compliant wall is met when the contact starts, not at the kink's centre: the walls the
        # secondary's flights reach are where the contact begins; refit them with the contact model
        q, g_il, _, _ = _impact_law_scan(ctx, 0.7, 1.3, lambda scale: ctx.flights(im, clearance_scale=scale), imp=im)
        groups["impact_law"] = g_il
        params["contact_clearance_over_sheet"] = q
    return dict(groups=groups, k=2 if ctx.il is not None else 1, params=params, errors=errors,
                cv_gain=float(np.mean(gains)))


def stick_phases(ctx: Ctx, V0=None):
    """Samples where the mass moves with the belt for a sustained time: (mask, belt speed used, velocity).

    The velocity comes from a local quadratic fit over a window just long enough to resolve the belt
    speed against the noise (velocity noise <= V0/10), and at least a 25th of a natural period."""
    period = 2 * math.pi / ctx.omega_rig
    if V0 is None:
        V0 = ctx.rec.rig.belt_speed_m_per_s
    sx, dt = ctx.sigma_x, ctx.dt
    if V0 is None:  # the mode of the velocity distribution: stuck samples pile up at the belt speed
        hist, edges = np.histogram(ctx.v, bins=400)
        V0 = float(0.5 * (edges[np.argmax(hist)] + edges[np.argmax(hist) + 1]))
    n_need = (_velocity_noise(sx, 1, dt) / (0.1 * max(abs(V0), 1e-12))) ** (2 / 3)  # window for noise V0/10
    n_w = _odd(max(period / 25 / dt, n_need))
    if n_w > len(ctx.x) // 4:
        return np.zeros(len(ctx.x), bool), V0, ctx.v
    v = savgol_filter(ctx.x, n_w, 2, deriv=1, delta=dt)
    sigma_v = _velocity_noise(sx, n_w, dt)
    tol = max(5 * sigma_v, 0.02 * abs(V0))
    near = np.abs(v - V0) < tol
    # sustained: runs at least one window long; a window reads the belt speed only when it lies
    # mostly inside the stick, so each run is trimmed by a quarter window at both ends
    mask = np.zeros_like(near)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], near.astype(int), [0]])))
    for a, b in zip(edges[::2], edges[1::2]):
        if b - a >= n_w:
            mask[a + n_w // 4:b - n_w // 4] = True
    return mask, V0, v


def candidate_stick_slip(ctx: Ctx):
    mask, V0, v_s = stick_phases(ctx)
    frac = float(mask.mean())
    if frac < 0.02:
        return dict(group=None, k=2, params={"stick_fraction": frac}, errors={}, cv_gain=0.0,
                    note=f"the mass moves with the belt in only {frac * 100:.1f} % of the samples")
    wf = ctx.wf
    A, b = wf.masked(~mask)

    def fit(rows):
        th, *_ = np.linalg.lstsq(A[rows], b[rows], rcond=None)
        return (b - A @ th) / wf.norm

    r = fit(np.ones(len(b), bool))
    g0 = ctx.groups["free_flight"]
    g = Group("free_flight", r, g0.sigma, g0.n_eff, g0.block)
    gains = []
    for blk in (0, 1):
        tr, te = wf.block != blk, wf.block == blk
        rc = fit(tr)
        _, rb, _ = wf.fit(rows=tr)
        gains.append(1 - np.sqrt(np.mean(rc[te] ** 2)) / np.sqrt(np.mean(rb[te] ** 2)))
    # release levels: displacement (from the offset) at the end of each stick phase
    ends = np.flatnonzero(mask[:-1] & ~mask[1:])
    x0, w = ctx.coef["x0"], ctx.coef["omega"]
    rel = (ctx.x[ends] - ctx.offset[ends]) / x0 if len(ends) else np.array([np.nan])
    return dict(group=g, k=2, params={"belt_speed_m_per_s": V0, "v_belt_nondim": V0 / (x0 * w),
                                      "s_static": float(np.nanmean(rel)), "stick_fraction": frac,
                                      "stick_phases": int(len(ends))},
                errors={"belt_speed_m_per_s": float(np.std(v_s[mask]) / math.sqrt(max(1, len(ends)))),
                        "s_static": float(np.nanstd(rel) / math.sqrt(max(1, len(ends))))},
                cv_gain=float(np.mean(gains)), mask=mask)


FITTERS = {
    "secondary_friction": candidate_secondary_friction,
    "contact_compliance": candidate_compliance,
    "restitution_velocity": candidate_restitution,
    "stick_slip": candidate_stick_slip,
    "spring_nonlinearity": lambda c: candidate_free_flight(c, "spring_nonlinearity", ("kappa2", "kappa3")),
    "clearance_asymmetry": candidate_asymmetry,
    "friction_higher_order": lambda c: candidate_free_flight(c, "friction_higher_order", ("delta4", "delta5")),
    "track_friction": lambda c: _track_friction.candidate(c),  # runtime/track_friction.py
}
assert set(FITTERS) == set(EFFECT_IDS), "every effect of derivation/extensions.py needs a fitter"


def explain(effect, params, errors):
    from ..derivation.extensions import EFFECTS

    eff = next(e for e in EFFECTS if e.id == effect)
    ps = ", ".join(f"{k} = {v:.4g}" + (f" +- {errors[k]:.2g}" if k in errors and np.isfinite(errors[k]) else "")
                   for k, v in params.items() if isinstance(v, (int, float)))
    return f"left out: {eff.physics}. Fitted: {ps}."


# --- localization --------------------------------------------------------------------------------
def localize(ctx: Ctx) -> dict:
    g = ctx.groups["free_flight"]
    wf = ctx.wf
    c = wf.centres
    z = g.r / g.sigma
    x0, w = ctx.coef["x0"], ctx.coef["omega"]
    u = (ctx.x[c] - ctx.offset[c]) / x0
    up = ctx.v[c] / (x0 * w)
    ph = _phase(ctx.t, ctx.x, ctx.omega_rig)[c]

    def binned(values, edges, labels):
        out = []
        for lo, hi, lab in zip(edges[:-1], edges[1:], labels):
            sel = (values >= lo) & (values < hi)
            if sel.sum() >= 3:
                out.append({"bin": lab, "misfit": float(np.sqrt(np.mean(z[sel] ** 2))), "windows": int(sel.sum())})
        return out

    T = ctx.t[c]
    tb = np.linspace(T[0], T[-1] + 1e-9, 9)
    au, aup = np.abs(u), np.abs(up)
    out = {
        "free_flight_misfit": g.misfit,
        "time": binned(T, tb, [f"{a:.2f}-{b:.2f} s" for a, b in zip(tb[:-1], tb[1:])]),
        "phase": binned(ph, np.linspace(-math.pi, math.pi, 9), [f"{k * 45 - 180}..{k * 45 - 135} deg" for k in range(8)]),
        "speed": binned(aup, np.append(np.quantile(aup, [0, 0.25, 0.5, 0.75]), np.inf), ["slow", "", "", "fast"]),
        "displacement": binned(au, np.append(np.quantile(au, [0, 0.25, 0.5, 0.75]), np.inf), ["near centre", "", "", "large"]),
    }
    vb = ctx.rec.rig.belt_speed_m_per_s
    if vb:
        n_sg = _odd(2 * math.pi / ctx.omega_rig / 8 / ctx.dt)
        sigma_v = _velocity_noise(ctx.sigma_x, n_sg, ctx.dt)
        near = np.abs(ctx.v[c] - vb) < max(0.1 * abs(vb), 3 * sigma_v)
        out["near_belt_speed"] = {"misfit_near": float(np.sqrt(np.mean(z[near] ** 2))) if near.sum() > 2 else None,
                                  "misfit_elsewhere": float(np.sqrt(np.mean(z[~near] ** 2))) if (~near).sum() > 2 else None}
    for name in ("impact_shape", "impact_law"):
        if name in ctx.groups:
            out[f"{name}_misfit"] = ctx.groups[name].misfit
    # spectrum of the residual: its dominant frequency against the motion's
    if len(z) > 32:
        dtc = float(np.median(np.diff(T)))
        f = np.fft.rfftfreq(len(z), dtc)
        P = np.abs(np.fft.rfft((g.r - g.r.mean()) * np.hanning(len(z)))) ** 2
        fpk = float(f[1 + np.argmax(P[1:])])
        out["residual_peak_Hz"] = fpk
        out["residual_peak_over_motion"] = fpk / (w / (2 * math.pi))
    worst = []
    for key in ("time", "phase", "speed", "displacement"):
        if out[key]:
            b = max(out[key], key=lambda d: d["misfit"])
            worst.append(f"{key} {b['bin'] or 'middle'} (misfit {b['misfit']:.2f})")
    out["summary"] = "; ".join(worst)
    return out


def _sparse_residual(ctx: Ctx):
    """STLSQ of the free-flight residual on polynomial features of (u, u'): the residual's structure."""
    x0, w = ctx.coef["x0"], ctx.coef["omega"]
    u = (ctx.x - ctx.offset) / x0
    up = ctx.v / (x0 * w)
    names, cols = [], []
    for i in range(4):
        for j in range(6 - i):
            if i + j == 0:
                continue
            names.append(f"u^{i} u'^{j}".replace("u^0 ", "").replace(" u'^0", "").replace("^1", ""))
            cols.append(ctx.wf.conv(u**i * up**j) / ctx.wf.norm)
    names.append("sign(u')")
    cols.append(ctx.wf.conv(np.tanh(up / 0.01)) / ctx.wf.norm)
    Phi = np.column_stack(cols)
    y = ctx.groups["free_flight"].r / x0
    scale = np.linalg.norm(Phi, axis=0) + 1e-300
    Z = Phi / scale
    coef = np.linalg.lstsq(Z, y, rcond=None)[0]
    for _ in range(10):
        small = np.abs(coef) < 0.1 * np.max(np.abs(coef))
        coef[small] = 0
        big = ~small
        if big.sum() == 0:
            break
        coef[big] = np.linalg.lstsq(Z[:, big], y, rcond=None)[0]
    c = coef / scale
    share = 1 - np.sum((y - Phi @ c) ** 2) / max(np.sum(y**2), 1e-300)
    terms = sorted(((names[i], float(c[i])) for i in np.flatnonzero(c)), key=lambda kv: -abs(kv[1]))
    return {"terms": [{"feature": n, "coefficient": v} for n, v in terms[:6]], "explained_fraction": float(share)}


def diagnose(rec: Recording, log=lambda m: None, plots_dir=None, plots_format="png") -> dict:
    ctx = build_context(rec, log)
    base = {k: dict(rms=g.rms, misfit=g.misfit, n=len(g.r)) for k, g in ctx.groups.items()}
    log("baseline: " + ", ".join(f"{k} misfit {v['misfit']:.2f}" for k, v in base.items()))
    mismatch = localize(ctx)
    cands = []
    # the group that misfits most, relative to what counts as a misfit for it
    worst_group = max(ctx.groups.values(), key=lambda g: g.misfit / MISFIT[g.name])
    for eid in EFFECT_IDS:
        res = FITTERS[eid](ctx)
        groups = None if res is None else (res.get("groups") or ({res["group"].name: res["group"]}
                                                                  if res.get("group") is not None else None))
        if not groups:
            cands.append({"effect": eid, "applicable": False,
                          "note": (res or {}).get("note", "needs an impact damper on the rig sheet")})
            continue
        # chi^2 with the noise known, per residual and scaled to the baseline's count (a candidate may
        # use another subset of flights, and must not gain by dropping residuals); summed over groups
        dchi2, n_tot = 0.0, 0.0
        for name, g in groups.items():
            g0 = ctx.groups[name]
            dchi2 += g0.n_eff * (float(np.mean(g0.z2)) - float(np.mean(g.z2)))
            n_tot += g0.n_eff
        dbic = dchi2 - res["k"] * math.log(max(n_tot, 2))
        # it must act on the worst-fitting group and remove most of its excess misfit (above noise)
        main = worst_group.name if worst_group.name in groups else next(iter(groups))
        g, g0 = groups[main], ctx.groups[main]
        explained = ((g0.misfit**2 - g.misfit**2) / max(g0.misfit**2 - 1, 1e-12)) if main == worst_group.name else 0.0
        gain = 1 - g.rms / g0.rms if g0.rms > 0 else 0.0
        accepted = bool(dbic > DELTA_BIC and gain > MIN_GAIN and res["cv_gain"] > MIN_CV_GAIN
                        and worst_group.misfit > MISFIT[worst_group.name] and explained > MIN_EXPLAINED)
        cands.append({"effect": eid, "applicable": True, "group": main, "groups": sorted(groups),
                      "delta_bic": float(dbic), "rms_before": g0.rms, "rms_after": g.rms, "gain": float(gain),
                      "cv_gain": res["cv_gain"], "explained": float(explained), "misfit_after": g.misfit,
                      "params": {k: float(v) for k, v in res["params"].items()},
                      "errors": {k: float(v) for k, v in res["errors"].items()}, "accepted": accepted,
                      "_mask": res.get("mask"), "_group": g})
        log(f"  {eid}: delta BIC {dbic:9.1f}, RMS gain {gain * 100:5.1f} %, CV gain {res['cv_gain'] * 100:5.1f} %"
            + ("  accepted" if accepted else ""))
    ok = [c for c in cands if c.get("accepted")]
    if ok:
        best = max(ok, key=lambda c: c["delta_bic"])
        where = (f" Evidence: the {best['group']} residuals (misfit {ctx.groups[best['group']].misfit:.2f} -> "
                 f"{best['misfit_after']:.2f} x noise, {best['cv_gain'] * 100:.0f} % better on held-out data); "
                 f"the baseline misfits most at {mismatch['summary']}.")
        verdict = {"effect": best["effect"],
                   "explanation": explain(best["effect"], best["params"], best["errors"]) + where,
                   "group": best["group"], "rms_before": best["rms_before"], "rms_after": best["rms_after"],
                   "delta_bic": best["delta_bic"], "units": "m"}
    elif worst_group.misfit <= MISFIT[worst_group.name]:
        best = None
        verdict = {"effect": "none", "explanation": "the paper's model fits to within the measurement noise "
                   f"(largest misfit {worst_group.misfit:.2f} x noise, in {worst_group.name})",
                   "group": worst_group.name, "rms_before": worst_group.rms, "rms_after": worst_group.rms, "units": "m"}
    else:
        best = None
        structure = _sparse_residual(ctx)
        terms = ", ".join(f"{t['coefficient']:+.3g} {t['feature']}" for t in structure["terms"]) or "no dominant term"
        partial = [c for c in cands if c.get("applicable") and c["delta_bic"] > DELTA_BIC and c["cv_gain"] > MIN_CV_GAIN]
        part = ""
        if partial:
            pb = max(partial, key=lambda c: c["explained"])
            part = (f" The closest candidate, {pb['effect']}, removes only {pb['explained'] * 100:.0f} % of the excess "
                    "misfit.")
        verdict = {"effect": "unexplained",
                   "explanation": f"the baseline misfits ({worst_group.name}: {worst_group.misfit:.2f} x noise) and no "
                   f"candidate explains it.{part} Residual force (units k x0) ~ {terms} "
                   f"({structure['explained_fraction'] * 100:.0f} % of its variance, sparse regression on u, u')",
                   "group": worst_group.name, "rms_before": worst_group.rms, "rms_after": worst_group.rms,
                   "structure": structure, "units": "m"}
    if plots_dir:
        from . import plots

        plots.diagnosis(plots_dir, ctx, best, fmt=plots_format)
        verdict["plots"] = str(plots_dir)
    for c in cands:
        c.pop("_mask", None)
        c.pop("_group", None)
    baseline = {"params": {k: float(v) for k, v in ctx.coef.items()}, "groups": base, "noise_m": ctx.sigma_x,
                "spikes_removed": ctx.spikes, "impacts": 0 if ctx.imp is None else int(len(ctx.imp.t))}
    if ctx.il is not None:
        p, q = ctx.il[3]
        baseline["params"].update(rm=float(q), chi=float(p[0] * (1 + q) - 1))
    out = {"verdict": verdict, "baseline": baseline, "candidates": cands, "mismatch": mismatch,
           "recording": rec.path, "warnings": list(rec.warnings)}
    from . import simulation_check  # closing the loop: runtime/simulation_check.py

    out["simulation_check"] = simulation_check.for_diagnosis(
        ctx, verdict, plots_dir, augment=any(c["effect"] == "track_friction" and c["applicable"] for c in cands),
        fmt=plots_format)
    if rec.rig.source is not None:
        out["source"] = rec.rig.source
    return out
