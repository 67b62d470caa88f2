"""The search for an impact's time inside its local fit (impacts.fit_impacts), compiled.

The local model is a quartic background + dv * ramp(t - tau; Tc) + an acceleration jump at tau. A quartic
in (t - tau) spans the same space for every tau, so the background is projected out once per window (Q,
an orthonormal basis of it, whitened when the fit is) and only the two columns that move with tau are
refitted at each trial time: the same residual as the full least squares, without ~30 Python-level
solves per impact (they were most of diagnose's run time).
"""
from __future__ import annotations

import numba
import numpy as np

from ..generated import extensions as ext

GRID = 13  # trial shifts over [-1.5, 1.5] samples, then golden-section search
GOLDEN_STEPS = 12


@numba.njit(cache=True)
def ramp(s, Tc):
    """Displacement response to a unit velocity change at s = 0 spread over a contact of duration Tc (a
    kink when Tc = 0); the generated contact_compliance kernels, which hold in any time unit (here s)."""
    if Tc <= 0.0:
        return s if s > 0.0 else 0.0
    if s <= 0.0:
        return 0.0
    if s <= Tc:
        return ext.contact_compliance_contact_ramp_during(s, Tc)
    return ext.contact_compliance_contact_ramp_after(s, Tc)


@numba.njit(cache=True)
def kink_start(sh, Tc):
    """Where the ramp starts for a kink at sh: a contact's pulse is centred on the kink."""
    return sh - Tc / 2 if Tc > 0.0 else sh


@numba.njit(cache=True)
def shift_rss(ts, r0, Q, QT, Lw, whiten, Tc, sh):
    """Residual sum of squares of the local model with its kink at sh (s, from the window's origin; a
    contact's pulse is centred on it). r0: the samples (whitened when `whiten`) with the background
    projected out; Q, QT: the background's orthonormal basis and its transpose; Lw: the whitener (lower
    triangular: the inverse of the covariance's Cholesky factor)."""
    tau = kink_start(sh, Tc)
    n = ts.size
    C = np.zeros((n, 2))
    j0 = n  # both columns vanish before the kink (ts ascending)
    for i in range(n):
        s = ts[i] - tau
        if s > 0.0:
            j0 = min(j0, i)
            C[i, 0] = ramp(s, Tc)
            C[i, 1] = s * s
    if whiten:  # Lw is lower triangular: rows before the kink stay zero, and only columns from it count
        W = np.zeros((n, 2))
        for i in range(j0, n):
            a, b = 0.0, 0.0
            for j in range(j0, i + 1):
                a += Lw[i, j] * C[j, 0]
                b += Lw[i, j] * C[j, 1]
            W[i, 0], W[i, 1] = a, b
        C = W
    scale = np.sqrt(np.sum(C * C, axis=0))
    C = C - Q @ (QT @ C)
    # the residual of r0 off the two columns: Gram-Schmidt, twice for orthogonality (a column that the
    # background and the other explain to rounding adds nothing, as in an SVD's rank cut)
    r = r0.copy()
    q = np.zeros(n)
    for j in range(2):
        c = C[:, j].copy()
        for _ in range(2):
            c -= np.sum(q * c) * q
        norm = np.sqrt(np.sum(c * c))
        if norm <= 1e-12 * max(scale[j], 1e-300):
            continue
        q = c / norm
        r -= np.sum(q * r) * q
    return np.sum(r * r)


@numba.njit(cache=True)
def refine_shift(ts, r0, Q, QT, Lw, whiten, Tc, dt):
    """The kink's time to a small fraction of a sample (a grid, then golden-section search) and the
    residual's curvature there (for the time's standard error). Returns (shift, curvature)."""
    best_j, best_f = 0, np.inf
    grid = np.linspace(-1.5, 1.5, GRID) * dt
    for j in range(GRID):
        f = shift_rss(ts, r0, Q, QT, Lw, whiten, Tc, grid[j])
        if f < best_f:
            best_j, best_f = j, f
    a, b = grid[max(0, best_j - 1)], grid[min(GRID - 1, best_j + 1)]
    gr = (np.sqrt(5.0) - 1) / 2
    c1, c2 = b - gr * (b - a), a + gr * (b - a)
    f1 = shift_rss(ts, r0, Q, QT, Lw, whiten, Tc, c1)
    f2 = shift_rss(ts, r0, Q, QT, Lw, whiten, Tc, c2)
    for _ in range(GOLDEN_STEPS):
        if f1 < f2:
            b, c2, f2 = c2, c1, f1
            c1 = b - gr * (b - a)
            f1 = shift_rss(ts, r0, Q, QT, Lw, whiten, Tc, c1)
        else:
            a, c1, f1 = c1, c2, f2
            c2 = a + gr * (b - a)
            f2 = shift_rss(ts, r0, Q, QT, Lw, whiten, Tc, c2)
    sh = 0.5 * (a + b)
    h = 0.05 * dt
    f0 = shift_rss(ts, r0, Q, QT, Lw, whiten, Tc, sh)
    fp = shift_rss(ts, r0, Q, QT, Lw, whiten, Tc, sh + h)
    fm = shift_rss(ts, r0, Q, QT, Lw, whiten, Tc, sh - h)
    return sh, (fp - 2 * f0 + fm) / h**2


def background_projection(ts, xw, Lw=None):
    """(r0, Q, QT): the quartic background's orthonormal basis (whitened by Lw when given) and the
    samples xw with it projected out. The basis is built in t / half-width for conditioning; the span,
    and so the residuals, do not depend on that scale."""
    u = ts / max(float(np.max(np.abs(ts))), 1e-300)
    B = np.column_stack([u**p for p in range(5)])
    if Lw is not None:
        B = Lw @ B
    Q = np.ascontiguousarray(np.linalg.qr(B)[0])
    QT = np.ascontiguousarray(Q.T)
    return xw - Q @ (QT @ xw), Q, QT
