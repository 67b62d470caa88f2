"""matplotlib figures (Agg backend: files, no screen). Every figure is written atomically."""
from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from .files import write_atomic  # noqa: E402


def save(fig, path):
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    write_atomic(path, buf.getvalue())


def plot_identification(path, t, measured, model, fit):
    fig, ax = plt.subplots(figsize=(8, 3.2))
    ax.plot(t, measured * 1e3, ".", ms=2, color="0.4", label="measured (de-spiked)")
    ax.plot(t, model * 1e3, "-", lw=1.2, color="C3", label="model, restarted every period")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("X (mm)")
    ax.set_title(f"alpha={fit['alpha']:.4g}, beta={fit['beta']:.4g}, gamma={fit['gamma']:.4g}; "
                 f"fit error {fit['methods']['weak_form']['fit_error']:.3f}", fontsize=9)
    ax.legend(fontsize=8, loc="upper right")
    save(fig, path)


def time_and_spectrum(path, t_build, x_build, t_steady, x_steady, f_hz, power, title):
    fig, ax = plt.subplots(1, 3, figsize=(13, 3.4), gridspec_kw={"width_ratios": [2, 1, 1.2]})
    ax[0].plot(t_build, x_build, lw=0.6)
    ax[0].set(xlabel="t (s)", ylabel="x (mm)", title="from rest (as the experiment)")
    n = min(len(t_steady), int(1.0 / (t_steady[1] - t_steady[0])))
    ax[1].plot(t_steady[-n:] - t_steady[-n], x_steady[-n:], lw=0.8)
    ax[1].set(xlabel="t (s)", title="steady state, last second")
    ax[2].semilogy(f_hz, power + 1e-30, lw=0.8)
    ax[2].set(xlabel="f (Hz)", ylabel="power", xlim=(0, 40), title="power spectrum (steady state)")
    fig.suptitle(title, fontsize=9)
    save(fig, path)


def fig9(path, panels):
    fig, ax = plt.subplots(len(panels), 2, figsize=(11, 3 * len(panels)))
    for row, (label, t, x, f, p) in zip(ax, panels):
        row[0].plot(t - t[0], x, lw=0.8)
        row[0].set(xlabel="tau", ylabel="x1 (units of x0)", title=label)
        row[1].semilogy(f, p + 1e-30, lw=0.8)
        row[1].set(xlabel="Omega (units of sqrt(k/M))", ylabel="power", xlim=(0, 6), title="power spectrum")
    fig.tight_layout()
    save(fig, path)


def _xy(rows, method, chi, rm, start=None, where=None):
    pts = sorted((r["d0"], float(r["Ac_over_Au"])) for r in rows
                 if r["method"] == method and r["chi"] == chi and r["rm"] == rm
                 and (start is None or r["start"] == start) and r["Ac_over_Au"] != ""
                 and (where is None or where(r)))
    return [p[0] for p in pts], [p[1] for p in pts]


def ac_grid(path, rows, chis, rms):
    fig, ax = plt.subplots(len(chis), len(rms), figsize=(3.4 * len(rms), 2.8 * len(chis)), sharex=True, sharey=True)
    for i, chi in enumerate(chis):
        for j, rm in enumerate(rms):
            a = ax[i, j]
            # markers, not a line: the largest valid root jumps between branches along d0
            a.plot(*_xy(rows, "analytic", chi, rm, where=lambda r: r["status"] == "converged"), "+", color="k",
                   ms=6, label="analytical (largest valid root)")
            a.plot(*_xy(rows, "numeric", chi, rm, "limit-cycle"), "o", ms=3, color="C0", label="numerical, limit-cycle start")
            a.plot(*_xy(rows, "numeric", chi, rm, "rest"), "x", ms=3, color="C1", label="numerical, from rest")
            a.plot(*_xy(rows, "orbit", chi, rm, where=lambda r: r["stable"] is True), "s", ms=4, color="C2",
                   label="exact RL orbit, stable")
            a.plot(*_xy(rows, "orbit", chi, rm, where=lambda r: r["stable"] is False), "s", ms=4, mfc="none",
                   color="C3", label="exact RL orbit, unstable")
            a.set_title(f"chi = {chi}, rm = {rm}", fontsize=9)
            a.set_ylim(0, 1.1)
            if i == len(chis) - 1:
                a.set_xlabel("d0")
            if j == 0:
                a.set_ylabel("Ac/Au")
    ax[0, 0].legend(fontsize=6, loc="lower left")
    fig.tight_layout()
    save(fig, path)


def chi_bands(path, rows, rms, d0s):
    import numpy as np

    fig, ax = plt.subplots(1, len(rms), figsize=(3.6 * len(rms), 3.2), sharey=True)
    widths = {}
    for j, rm in enumerate(rms):
        a = ax[j]
        for (lo, mid, hi), color, name in (((0.65, 0.7, 0.75), "C0", "steel-steel 0.7"), ((0.55, 0.6, 0.65), "C3", "Al-Al 0.6")):
            curves = []
            for chi in (lo, mid, hi):
                x, y = _xy(rows, "numeric", chi, rm, "limit-cycle")
                curves.append(dict(zip(x, y)))
            xs = [d for d in d0s if all(d in c for c in curves)]
            ys = np.array([[c[d] for c in curves] for d in xs])
            if len(xs):
                a.fill_between(xs, ys.min(axis=1), ys.max(axis=1), color=color, alpha=0.25, label=f"{name} +- 0.05")
                a.plot(xs, ys[:, 1], "-", color=color, lw=1)
                widths[f"{name}, rm {rm}"] = float(np.mean(ys.max(axis=1) - ys.min(axis=1)))
            xa, ya = _xy(rows, "analytic", mid, rm, where=lambda r: r["status"] == "converged")
            a.plot(xa, ya, "+", color=color, ms=6)
        a.set(title=f"rm = {rm}", xlabel="d0", ylim=(0, 1.1))
    ax[0].set_ylabel("Ac/Au")
    fig.suptitle("numeric bands over chi +- 0.05 (line: nominal chi); +: analytic at nominal chi", fontsize=9)
    ax[0].legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    save(fig, path)
    return widths


def diagnosis(folder, ctx, best):
    """recording.png (signal, impacts, stick phases), residual.png (before/after), where.png (localization).

    Each time plot has the whole recording above and a zoom (a quarter of it, at most 15 s) below."""
    from pathlib import Path

    import numpy as np

    folder = Path(folder)
    t, x = ctx.t, ctx.x
    span = min((t[-1] - t[0]) / 4, 15.0)
    z0 = t[0] + 0.5 * (t[-1] - t[0] - span)
    zoom = (t >= z0) & (t <= z0 + span)
    mask = best.get("_mask") if best is not None else None
    fig, axes = plt.subplots(2, 1, figsize=(11, 5.5))
    for ax, sel in zip(axes, (slice(None), zoom)):
        ax.plot(t[sel], x[sel] * 1e3, lw=0.5, color="0.3", label="recording (de-spiked)")
        if ctx.imp is not None and len(ctx.imp.t):
            s_imp = (ctx.imp.t >= t[sel][0]) & (ctx.imp.t <= t[sel][-1])
            ax.plot(ctx.imp.t[s_imp], ctx.imp.x[s_imp] * 1e3, "|", color="C1", ms=8, label="impacts found")
        if mask is not None:
            ax.fill_between(t[sel], x.min() * 1e3, x.max() * 1e3, where=mask[sel], color="C2", alpha=0.25, lw=0,
                            label="stick phases (moves with the belt)")
        ax.set(xlabel="t (s)", ylabel="X (mm)")
    axes[0].set_title(f"{ctx.rec.path}: whole recording (top), zoom (bottom)", fontsize=9)
    axes[0].legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    save(fig, folder / "recording.png")
    g0 = ctx.groups["free_flight"] if best is None else ctx.groups[best["group"]]
    ff = g0.name == "free_flight"
    xs = t[ctx.wf.centres] if ff else np.arange(len(g0.r))
    fig, axes = plt.subplots(2, 1, figsize=(11, 5.5))
    for ax, lim in zip(axes, (None, (z0, z0 + span) if ff else (0, min(len(xs), 400)))):
        ax.plot(xs, g0.r * 1e6, ".", ms=2, color="C3", label=f"paper's model (RMS {g0.rms * 1e6:.3g} um)")
        if best is not None:
            g = best["_group"]
            ax.plot(xs[: len(g.r)], g.r[: len(xs)] * 1e6, ".", ms=2, color="C0",
                    label=f"with {best['effect']} (RMS {g.rms * 1e6:.3g} um)")
        ax.plot(xs, g0.sigma * 1e6, "-", color="k", lw=0.6, label="noise level (+-)")
        ax.plot(xs, -g0.sigma * 1e6, "-", color="k", lw=0.6)
        if lim is not None:
            ax.set_xlim(*lim)
        ax.set(xlabel="t (s)" if ff else f"{g0.name} residual index", ylabel="residual (um)")
    axes[0].set_title(f"{g0.name} residual, before and after, in metres (force / k for free flight)", fontsize=9)
    axes[0].legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    save(fig, folder / "residual.png")
    gf = ctx.groups["free_flight"]
    c = ctx.wf.centres
    x0, w = ctx.coef["x0"], ctx.coef["omega"]
    fig, ax = plt.subplots(1, 2, figsize=(11, 3.2))
    ax[0].plot(ctx.v[c] / (x0 * w), gf.r / gf.sigma, ".", ms=2)
    ax[0].set(xlabel="u' (velocity, x0 omega)", ylabel="residual / noise", title="free-flight residual against velocity")
    ax[1].plot((x[c] - ctx.offset[c]) / x0, gf.r / gf.sigma, ".", ms=2)
    ax[1].set(xlabel="u (displacement, x0)", title="against displacement")
    save(fig, folder / "where.png")


_SPECIAL_MARKERS = {"fold": "^", "period doubling": "s", "Neimark-Sacker": "D", "grazing": "x", "boundary": "|",
                    "branch point": "*"}


def bifurcation_diagram(path, panels):
    """Per panel (title, brute rows, orbit segments, orbit specials, analytic segments, analytic specials,
    paper d0): Poincare points x1' vs d0 with continued branches above, lambda_max vs d0 beneath."""
    fig, axes = plt.subplots(2, len(panels), figsize=(6.5 * len(panels), 7.5), sharex="col",
                             gridspec_kw={"height_ratios": [2.2, 1]}, squeeze=False)
    for k, (title, rows, osegs, ospec, asegs, aspec, d0_paper) in enumerate(panels):
        ax, axl = axes[0, k], axes[1, k]
        for start, color in (("limit-cycle", "C0"), ("rest", "C1")):
            xs = [(r[0], v) for r in rows if r[1] == start for v in r[7]]
            if xs:
                ax.plot(*zip(*xs), ",", color=color, alpha=0.7)
                ax.plot([], [], ".", color=color, label=f"simulated from {start}")
            lam = [(r[0], r[3], r[3] - r[4], r[5] - r[3]) for r in rows if r[1] == start and r[3] == r[3]]
            if lam:
                d, l_, lo, hi = zip(*lam)
                axl.errorbar(d, l_, yerr=[lo, hi], fmt=".", color=color, ms=4, lw=0.8, label=start)
        for seg in osegs:
            for a, b in zip(seg, seg[1:]):
                ax.plot([a[0], b[0]], [a[1], b[1]], "-" if a[2] and b[2] else "--", color="k", lw=1.0)
        ax.plot([], [], "k-", label="exact orbit, stable")
        ax.plot([], [], "k--", label="exact orbit, unstable")
        for seg in asegs:
            ax.plot(*zip(*seg), ":", color="0.5", lw=1.2)
        ax.plot([], [], ":", color="0.5", label="analytic (equivalent linearization)")
        for kind, p, x in ospec + aspec:
            ax.plot(p, x, _SPECIAL_MARKERS.get(kind, "o"), color="C3", ms=6, mfc="none")
        for kind, m in _SPECIAL_MARKERS.items():
            if any(s[0] == kind for s in ospec + aspec):
                ax.plot([], [], m, color="C3", mfc="none", label=kind)
        ax.axvline(d0_paper, color="C2", lw=0.8)
        axl.axvline(d0_paper, color="C2", lw=0.8)
        ax.set(title=title, ylabel="x1' just after right-wall impacts")
        ax.legend(fontsize=7, loc="best")
        axl.axhline(0, color="0.6", lw=0.6)
        axl.set(xlabel="d0", ylabel="lambda_max (per tau)")
        axl.legend(fontsize=7)
    save(fig, path)
