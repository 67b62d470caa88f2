"""An accelerometer's impacts as pulses: their shape, rigid or compliant.

An accelerometer sample is the acceleration averaged over its sample interval [t_j - dt/2, t_j + dt/2]
(the input convention of docs/recording-format.md, and the blind catalogue's), so a velocity jump dv
shows as dv / dt times the difference, across the interval, of the velocity's response to a unit jump:
a rigid impact puts the whole jump in the one interval that holds it; a contact of duration Tc spreads
it as derivation/extensions.contact_compliance's half-sine force does (its generated
contact_velocity_during kernel), with shape modes that vanish at the contact's ends
(contact_velocity_mode) so that the force may take any shape over the contact, not only the
half-sine's. Around each impact the acceleration is fitted as a smooth background (`background`)
plus that pulse, with the contact's start and the jump free per impact, the duration and the shape
shared by all impacts.

The residuals of the rigid fit are the baseline's `impulse_shape` group; contact_compliance refits
them with Tc and the shape's modes. Units inside: samples (time) and m/s^2 (acceleration); Tc is
reported in s and in units of 1/omega.
"""
from __future__ import annotations

import math

import numba
import numpy as np

from ..generated import extensions as ext

MIN_HALF = 8  # samples either side of an impact: the background needs several beyond the pulse
MAX_HALF = 40
START_STEP = 0.05  # grid of a contact's start within the samples (samples)
N_BACKGROUND = 6  # background's regressors
MODES = (0, 2, 4, 6)  # shape corrections tried beyond the half-sine; the fewest that BIC allows
ALTERNATIONS = 4  # per-impact (jump, start) and the shared shape, fitted in turn


@numba.njit(cache=True)
def _response(s, Tc, k, out):
    # k = 0: the half-sine's velocity response to a unit jump; k >= 1: its k-th shape mode. Tc and s in
    # samples: both depend on s / Tc only. Rigid (Tc = 0): the jump at s = 0.
    for i in range(len(s)):
        if s[i] <= 0.0:
            out[i] = 0.0
        elif s[i] >= Tc:
            out[i] = 1.0 if k == 0 else 0.0
        elif k == 0:
            out[i] = ext.contact_compliance_contact_velocity_during(s[i], Tc)
        else:
            out[i] = ext.contact_compliance_contact_velocity_mode(s[i], Tc, float(k))


def response(s, Tc, k=0):
    s = np.ascontiguousarray(s, dtype=float)
    out = np.empty(len(s))
    _response(s, float(Tc), int(k), out)
    return out


def pulse(offsets, start, Tc, k=0):
    """Mean acceleration over each sample interval (centred on `offsets`, samples) of a unit velocity
    jump whose contact starts at `start` and lasts Tc (samples), times dt; k >= 1: of its k-th shape mode."""
    j = np.asarray(offsets, float)
    return response(j + 0.5 - start, Tc, k) - response(j - 0.5 - start, Tc, k)


def background(j, L, phase_step):
    """Regressors of the smooth acceleration over a window (offsets j, samples): the harmonic motion at
    the natural frequency (phase_step = omega dt per sample), a line for friction's slow part, and at
    the impact a step (friction changes with the velocity that jumps there) and a change of slope (the
    spring's force changes at omega^2 times the velocity, which jumps there)."""
    th = phase_step * j
    after = (j >= 0).astype(float)
    cols = [np.ones_like(j), j / L, np.cos(th), np.sin(th), after, after * j / L]
    return np.column_stack(cols)


def window_half(times, dt):
    """Samples either side of an impact: a quarter of the median spacing of impacts, within
    MIN_HALF..MAX_HALF (a contact lasts a fraction of a flight between impacts)."""
    gaps = np.diff(np.sort(times)) / dt
    q = 0.25 * float(np.median(gaps)) if len(gaps) else MIN_HALF
    return int(min(MAX_HALF, max(MIN_HALF, round(q))))


class Pulses:
    """The acceleration around each isolated impact, and its fit by a pulse of a given duration and shape."""

    def __init__(self, t, a, times, omega, half=None):
        dt = float(t[1] - t[0])
        self.dt = dt
        self.half = L = window_half(times, dt) if half is None else int(half)
        idx = np.round((np.asarray(times) - t[0]) / dt).astype(int)
        # centre on the largest sample near the detected time, and keep impacts whose window holds no
        # other impact's pulse (one more pulse there is no shape of this one)
        keep, centres = [], []
        for k, i in enumerate(idx):
            if i < L + 2 or i > len(a) - L - 3:
                continue
            near = np.abs(idx - i)
            near[k] = 10**9
            if near.min() <= L + 3:
                continue
            loc = a[i - 2:i + 3] - np.median(a[i - L:i + L + 1])
            centres.append(i - 2 + int(np.argmax(np.abs(loc))))
            keep.append(k)
        self.which = np.array(keep, int)
        self.centres = np.array(centres, int)
        self.offsets = np.arange(-L, L + 1)
        self.Y = (np.array([a[c - L:c + L + 1] for c in self.centres]) if len(self.centres)
                  else np.zeros((0, 2 * L + 1)))
        Q, _ = np.linalg.qr(background(self.offsets.astype(float), L, omega * dt))
        self.P = np.eye(len(self.offsets)) - Q @ Q.T  # what the background leaves
        self.Yp = self.Y @ self.P
        t_mid = 0.5 * (t[0] + t[-1])
        self.block = (t[self.centres] > t_mid).astype(int) if len(self.centres) else np.zeros(0, int)

    def _bank(self, Tc, K):
        """The projected pulses of each mode (K + 1, starts, samples) on the grid of contact starts."""
        starts = -0.5 * Tc + np.arange(-3.0, 3.0 + 1e-9, START_STEP)
        S = np.array([[pulse(self.offsets, s0, Tc, k) for s0 in starts] for k in range(K + 1)])
        return starts, S @ self.P

    def fit(self, Tc, K=0, shape=None, rows=None):
        """(residuals per impact and sample (m/s^2), jumps (m/s), contact starts (samples), shape modes) of the
        pulses of duration Tc (samples) at the impacts `rows` (default all): each impact's jump and start
        fitted, the K shape modes fitted in turn with them unless `shape` gives them."""
        starts, S = self._bank(Tc, K)
        Y = self.Yp if rows is None else self.Yp[rows]
        c = np.zeros(K) if shape is None else np.asarray(shape, float)
        for it in range(ALTERNATIONS if (K and shape is None) else 1):
            comp = S[0] + np.tensordot(c, S[1:], axes=(0, 0)) if K else S[0]
            n2 = np.maximum(np.sum(comp**2, axis=1), 1e-300)
            proj = Y @ comp.T  # (impacts, starts)
            best = np.argmax(proj**2 / n2, axis=1)
            amp = proj[np.arange(len(best)), best] / n2[best]
            if not K or shape is not None or it == ALTERNATIONS - 1:
                break
            # the shared shape, given each impact's jump and start: linear least squares
            A = np.stack([amp[:, None] * S[k + 1][best] for k in range(K)], axis=-1).reshape(-1, K)
            c = np.linalg.lstsq(A, (Y - amp[:, None] * S[0][best]).ravel(), rcond=None)[0]
        resid = Y - amp[:, None] * comp[best]
        return resid, amp * self.dt, starts[best], c

    def pulse_at(self, start, Tc, shape=()):
        """The pulse (unprojected, times dt per unit jump) of a contact starting at `start` with these modes."""
        p = pulse(self.offsets, start, Tc)
        for k, ck in enumerate(shape, start=1):
            p = p + ck * pulse(self.offsets, start, Tc, k)
        return p

    @property
    def dof_share(self):
        """Share of each window's samples left free by the fit (background, jump, start)."""
        n = len(self.offsets)
        return (n - N_BACKGROUND - 2) / n


def durations(half):
    """Contact durations tried (samples): rigid, then a geometric grid from one sample (a shorter pulse can
    lie inside one interval, where it is the rigid one) up to what a window holds."""
    return np.concatenate([[0.0], np.geomspace(1.0, max(2.0, 2.0 * half - 6.0), 24)])


def parameters(P: Pulses, fit) -> int:
    """What a contact fits beyond the rigid impact: its duration, its shape's modes, and each impact's
    start within its samples (a rigid pulse is the same anywhere in its interval; a contact's is not)."""
    return 1 + int(fit["K"]) + len(P.centres)


def best_contact(P: Pulses, sigma2, per_sample, rows=None):
    """The contact pulse that fits the impacts `rows` best: (Tc samples, modes K, shape, rss, its standard
    error in Tc (samples), per-duration table). For each number of modes, Tc on `durations` and then on a
    finer grid about the best; the number of modes by BIC (chi^2 with the noise variance sigma2 per
    sample and `per_sample` effective residuals per sample)."""
    n = P.Y.size if rows is None else int(np.size(P.Y[rows]))

    def rss(T, K):
        r, _, _, c = P.fit(T, K, rows=rows)
        return float(np.sum(r**2)), c

    best = None
    grid = durations(P.half)
    for K in MODES:
        coarse = [rss(T, K)[0] for T in grid]
        if K == 0:
            half_sine = np.array(coarse) / sigma2 * per_sample  # chi^2 of the half-sine at each duration
        j = int(np.argmin(coarse))
        fine = np.linspace(grid[max(0, j - 1)], grid[min(len(grid) - 1, j + 1)], 9)
        vals = [rss(T, K) for T in fine]
        i = int(np.argmin([v[0] for v in vals]))
        chi2 = np.array([v[0] for v in vals]) / sigma2 * per_sample
        bic = chi2[i] + (1 + K) * math.log(max(n * per_sample, 2))
        err = math.inf
        if 0 < i < len(fine) - 1:  # curvature of chi^2 in Tc: its standard error (Fisher information)
            a2 = np.polyfit(fine[i - 1:i + 2], chi2[i - 1:i + 2], 2)[0]
            err = math.sqrt(1.0 / a2) if a2 > 0 else math.inf
        if best is None or bic < best["bic"]:
            best = dict(Tc=float(fine[i]), K=K, shape=vals[i][1], rss=vals[i][0], bic=bic, error=err)
    best["durations"], best["half_sine_chi2"] = grid, half_sine
    return best


def shortest_seen(fit, threshold):
    """The shortest half-sine contact (samples) this recording would have shown: the first duration whose
    forced fit raises chi^2 above the best fit's by more than `threshold`, beyond the best duration when
    that is rigid, else the best itself (None when no duration on the grid is rejected)."""
    T, chi2 = fit["durations"], fit["half_sine_chi2"]
    j0 = int(np.argmin(chi2))
    for j in range(j0 + 1, len(T)):
        if chi2[j] - chi2[j0] > threshold:
            return float(T[j]) if T[j0] == 0 else float(T[j0])
    return None
