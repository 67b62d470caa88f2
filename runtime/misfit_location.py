"""Where the paper's model misfits a recording: the free-flight residual binned by time, phase, speed and
displacement, beside the belt speed, and its spectrum (`localize`, diagnose's `mismatch`), and the
residual force's structure by sparse regression on (u, u') (`sparse_residual`, for `unexplained`)."""
from __future__ import annotations

import math

import numpy as np

from .baseline import Ctx, _phase
from .noise import velocity_noise
from .signal import odd


def localize(ctx: Ctx) -> dict:
    """The free-flight misfit (RMS of residual / noise) per bin of time, phase, speed and displacement, near
    the belt speed and away from it, the other groups' misfits, the residual's peak frequency; `summary`
    names the worst bin of each."""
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
        n_sg = odd(2 * math.pi / ctx.omega_rig / 8 / ctx.dt)
        sigma_v = velocity_noise(ctx.sigma_x, n_sg, ctx.dt)
        near = np.abs(ctx.v[c] - vb) < max(0.1 * abs(vb), 3 * sigma_v)
        out["near_belt_speed"] = {"misfit_near": float(np.sqrt(np.mean(z[near] ** 2))) if near.sum() > 2 else None,
                                  "misfit_elsewhere": float(np.sqrt(np.mean(z[~near] ** 2))) if (~near).sum() > 2 else None}
    for name in ("impact_shape", "impulse_shape", "impact_law"):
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


def sparse_residual(ctx: Ctx):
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
