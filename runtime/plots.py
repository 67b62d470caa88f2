"""matplotlib figures, one style for all (Agg backend: files, no screen). Every figure is written atomically.

Sizes are journal column widths (SINGLE 3.4 in, DOUBLE 7 in) with 8 pt text at that size, so a
figure printed at its width reads as the body of a paper; symbols as in the paper (mathtext);
one legend per figure, outside the axes, listing only what is drawn. The format (png, pdf, svg)
is the file's suffix."""
from __future__ import annotations

import functools
import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .files import write_atomic  # noqa: E402

FORMATS = ("png", "pdf", "svg")
SINGLE, DOUBLE = 3.4, 7.0  # inches: one and two journal columns
PNG_DPI = 300
SPECTRUM_DECADES = 8  # spectra shown down to 1e-8 of their peak: below that is integration noise
STYLE = {
    "font.size": 8, "axes.titlesize": 8, "axes.labelsize": 8, "xtick.labelsize": 7, "ytick.labelsize": 7,
    "legend.fontsize": 7, "figure.titlesize": 8, "lines.linewidth": 0.8, "lines.markersize": 3,
    "axes.linewidth": 0.6, "xtick.major.width": 0.6, "ytick.major.width": 0.6, "legend.frameon": False,
    "mathtext.fontset": "dejavusans", "svg.hashsalt": "impactdamper", "savefig.pad_inches": 0.02,
}
# the paper's symbols
D0, RM, CHI, AC_AU, OMEGA, TAU, X1 = r"$d_0$", r"$r_m$", r"$\chi$", r"$A_c/A_u$", r"$\Omega$", r"$\tau$", r"$x_1$"


def figure_name(stem, fmt="png"):
    """`stem.fmt`, after checking fmt (what --format accepts)."""
    from .params import InputError

    if fmt not in FORMATS:
        raise InputError(f"--format must be one of {', '.join(FORMATS)}, got {fmt!r}")
    return f"{stem}.{fmt}"


def figure_path(path, fmt=None):
    """The file a figure option names: its suffix gives the format unless `fmt` is given (then the
    suffix is added when missing); no known suffix and no fmt: png."""
    from .params import InputError

    path = Path(path)
    suffix = path.suffix.lstrip(".").lower()
    if fmt is None:
        return path if suffix in FORMATS else path.with_name(path.name + ".png")
    figure_name("x", fmt)
    if suffix == fmt:
        return path
    if suffix in FORMATS:
        raise InputError(f"{path}: the suffix says {suffix}, --format says {fmt}")
    return path.with_name(f"{path.name}.{fmt}")


def styled(func):
    @functools.wraps(func)
    def wrapper(*args, **kw):
        with plt.rc_context(STYLE):
            return func(*args, **kw)

    return wrapper


def save(fig, path):
    """Write the figure in the format its suffix names (png at PNG_DPI; pdf and svg without dates, so
    the same figure gives the same file)."""
    path = Path(path)
    fmt = path.suffix.lstrip(".").lower()
    figure_name("x", fmt)
    buf = io.BytesIO()
    meta = {"CreationDate": None} if fmt == "pdf" else {"Date": None} if fmt == "svg" else {}
    fig.savefig(buf, format=fmt, dpi=PNG_DPI, bbox_inches="tight", metadata=meta)
    plt.close(fig)
    write_atomic(path, buf.getvalue())


def shared_legend(fig, axes, ncol=3, where="top"):
    """One legend for the figure, outside the axes: every label drawn with data, once."""
    seen = {}
    for ax in np.ravel(axes):
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab.startswith("_") or lab in seen:
                continue
            xd = getattr(h, "get_xdata", None)
            if xd is not None and len(xd()) == 0:  # a marker with no points: not in the legend
                continue
            seen[lab] = h
    if not seen:
        return
    if where == "top":
        fig.legend(seen.values(), seen.keys(), loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=ncol,
                   borderaxespad=0.2, handletextpad=0.4, columnspacing=1.2)
    else:
        fig.legend(seen.values(), seen.keys(), loc="center left", bbox_to_anchor=(1.0, 0.5), ncol=1)


def spectrum(ax, f, p, xmax):
    """Power relative to its peak, on a log axis cut SPECTRUM_DECADES below the peak."""
    f, p = np.asarray(f), np.asarray(p, float)
    sel = (f > 0) & (f <= xmax)
    rel = p / p[sel].max() if sel.any() and p[sel].max() > 0 else p
    floor = 10.0 ** -SPECTRUM_DECADES
    ax.semilogy(f[sel], np.maximum(rel[sel], 1e-30), lw=0.6)  # below the floor: off the axis, not on it
    ax.set_ylim(floor, 2.0)
    ax.set_xlim(0, xmax)
    ax.set_ylabel("power / peak")


@styled
def plot_identification(path, t, measured, model, fit):
    fig, ax = plt.subplots(figsize=(DOUBLE, 2.2))
    ax.plot(t, measured * 1e3, ".", ms=1.5, color="0.4", label="measured (de-spiked)")
    ax.plot(t, model * 1e3, "-", color="C3", label="model, restarted every period")
    ax.set_xlabel("$t$ (s)")
    ax.set_ylabel("$X$ (mm)")
    ax.set_title(rf"$\alpha$ = {fit['alpha']:.4g}, $\beta$ = {fit['beta']:.4g}, $\gamma$ = {fit['gamma']:.4g}; "
                 f"fit error {fit['methods']['weak_form']['fit_error']:.3f}")
    shared_legend(fig, ax, ncol=2)
    save(fig, path)


@styled
def time_and_spectrum(path, t_build, x_build, t_steady, x_steady, f_hz, power, title=None):
    """Figs. 5-6: build-up from rest, the last second of the steady state, its spectrum (Hz)."""
    fig, ax = plt.subplots(1, 3, figsize=(DOUBLE, 2.1), gridspec_kw={"width_ratios": [2, 1, 1.2]})
    ax[0].plot(t_build, x_build, lw=0.5)
    ax[0].set(xlabel="$t$ (s)", ylabel="$x$ (mm)", title="(a) from rest")
    n = min(len(t_steady), int(1.0 / (t_steady[1] - t_steady[0])))
    ax[1].plot(t_steady[-n:] - t_steady[-n], x_steady[-n:])
    ax[1].set(xlabel="$t$ (s)", title="(b) steady state, last second")
    peak = f_hz[int(np.argmax(power[1:])) + 1]
    spectrum(ax[2], f_hz, power, xmax=max(4.5 * peak, 1e-9))  # the first four harmonics
    ax[2].set(xlabel="$f$ (Hz)", title="(c) spectrum, steady state")
    if title:
        fig.suptitle(title)
    fig.tight_layout(pad=0.3, w_pad=0.8)
    save(fig, path)


@styled
def fig9(path, panels):
    """Fig. 9: per case, the steady time series and its spectrum (non-dimensional)."""
    fig, ax = plt.subplots(len(panels), 2, figsize=(DOUBLE, 1.9 * len(panels)), squeeze=False,
                           gridspec_kw={"width_ratios": [1.6, 1]})
    for row, (label, t, x, f, p) in zip(ax, panels):
        row[0].plot(t - t[0], x)
        row[0].set(xlabel=TAU, ylabel=rf"{X1} (units of $x_0$)", title=label)
        spectrum(row[1], f, p, xmax=6.0)
        row[1].set(xlabel=rf"{OMEGA} (units of $\sqrt{{k/M}}$)", title="spectrum")
    fig.tight_layout(pad=0.3, h_pad=0.6, w_pad=0.8)
    save(fig, path)


def _xy(rows, method, chi, rm, start=None, where=None):
    pts = sorted((r["d0"], float(r["Ac_over_Au"])) for r in rows
                 if r["method"] == method and r["chi"] == chi and r["rm"] == rm
                 and (start is None or r["start"] == start) and r["Ac_over_Au"] != ""
                 and (where is None or where(r)))
    return [p[0] for p in pts], [p[1] for p in pts]


@styled
def ac_grid(path, rows, chis, rms):
    """Figs. 10-11 for every chi (rows) and rm (columns): A_c/A_u against d0."""
    fig, ax = plt.subplots(len(chis), len(rms), figsize=(DOUBLE, 1.45 * len(chis) + 0.3), sharex=True, sharey=True,
                           squeeze=False)
    for i, chi in enumerate(chis):
        for j, rm in enumerate(rms):
            a = ax[i, j]
            # markers, not a line: the largest valid root jumps between branches along d0
            a.plot(*_xy(rows, "analytic", chi, rm, where=lambda r: r["status"] == "converged"), "+", color="k",
                   ms=4, mew=0.6, label="analytical (largest valid root)")
            a.plot(*_xy(rows, "numeric", chi, rm, "limit-cycle"), "o", ms=2.2, color="C0",
                   label="numerical, limit-cycle start")
            a.plot(*_xy(rows, "numeric", chi, rm, "rest"), "x", ms=2.5, mew=0.6, color="C1", label="numerical, from rest")
            a.plot(*_xy(rows, "orbit", chi, rm, where=lambda r: r["stable"] is True), "s", ms=2.5, color="C2",
                   label="exact RL orbit, stable")
            a.plot(*_xy(rows, "orbit", chi, rm, where=lambda r: r["stable"] is False), "s", ms=2.5, mfc="none",
                   mew=0.6, color="C3", label="exact RL orbit, unstable")
            if i == 0:
                a.set_title(rf"{RM} = {rm}")
            if j == len(rms) - 1:
                a.text(1.04, 0.5, rf"{CHI} = {chi}", transform=a.transAxes, rotation=-90, ha="left", va="center")
            a.set_ylim(0, 1.1)
            if i == len(chis) - 1:
                a.set_xlabel(D0)
            if j == 0:
                a.set_ylabel(AC_AU)
    fig.tight_layout(pad=0.3, h_pad=0.3, w_pad=0.3)
    shared_legend(fig, ax, ncol=3)
    save(fig, path)


@styled
def chi_bands(path, rows, rms, d0s):
    fig, ax = plt.subplots(1, len(rms), figsize=(DOUBLE, 2.0), sharey=True, squeeze=False)
    ax = ax[0]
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
                a.fill_between(xs, ys.min(axis=1), ys.max(axis=1), color=color, alpha=0.25,
                               label=rf"numerical, {CHI} = {name.split()[-1]} $\pm$ 0.05 ({name.split()[0]})")
                a.plot(xs, ys[:, 1], "-", color=color, label=rf"numerical, nominal {CHI} = {mid}")
                widths[f"{name}, rm {rm}"] = float(np.mean(ys.max(axis=1) - ys.min(axis=1)))
            xa, ya = _xy(rows, "analytic", mid, rm, where=lambda r: r["status"] == "converged")
            a.plot(xa, ya, "+", color=color, ms=4, mew=0.6, label=rf"analytical, {CHI} = {mid}")
        a.set(title=rf"{RM} = {rm}", xlabel=D0, ylim=(0, 1.1))
    ax[0].set_ylabel(AC_AU)
    fig.tight_layout(pad=0.3, w_pad=0.3)
    shared_legend(fig, ax, ncol=2)  # one column per material
    save(fig, path)
    return widths


@styled
def diagnosis(folder, ctx, best, fmt="png"):
    """recording, residual and where (.fmt), and pulses for an accelerometer's contact: signal with impacts and stick phases, residual before and
    after, and where the residual sits.

    Each time plot has the whole recording above and a zoom (a quarter of it, at most 15 s) below."""
    folder = Path(folder)
    t, x = ctx.t, ctx.x
    span = min((t[-1] - t[0]) / 4, 15.0)
    z0 = t[0] + 0.5 * (t[-1] - t[0] - span)
    zoom = (t >= z0) & (t <= z0 + span)
    mask = best.get("_mask") if best is not None else None
    fig, axes = plt.subplots(2, 1, figsize=(DOUBLE, 3.6))
    for ax, sel, what in zip(axes, (slice(None), zoom), ("(a) whole recording", f"(b) zoom, {span:.3g} s")):
        ax.plot(t[sel], x[sel] * 1e3, lw=0.4, color="0.3", label="recording (de-spiked)")
        if ctx.imp is not None and len(ctx.imp.t):
            s_imp = (ctx.imp.t >= t[sel][0]) & (ctx.imp.t <= t[sel][-1])
            ax.plot(ctx.imp.t[s_imp], ctx.imp.x[s_imp] * 1e3, "|", color="C1", ms=6, label="impacts found")
        if mask is not None:
            ax.fill_between(t[sel], x.min() * 1e3, x.max() * 1e3, where=mask[sel], color="C2", alpha=0.25, lw=0,
                            label="stick phases (moves with the belt)")
        ax.set(xlabel="$t$ (s)", ylabel="$X$ (mm)", title=what)
    fig.tight_layout(pad=0.3, h_pad=0.4)
    shared_legend(fig, axes, ncol=3)
    save(fig, folder / figure_name("recording", fmt))
    g0 = ctx.groups["free_flight"] if best is None else ctx.groups[best["group"]]
    ff = g0.name == "free_flight"
    k_u, unit = (1.0, "m/s²") if g0.name == "impulse_shape" else (1e6, "µm")  # accelerometer pulses: m/s²
    xs = t[ctx.wf.centres] if ff else np.arange(len(g0.r))
    fig, axes = plt.subplots(2, 1, figsize=(DOUBLE, 3.6))
    for ax, lim in zip(axes, (None, (z0, z0 + span) if ff else (0, min(len(xs), 400)))):
        ax.plot(xs, g0.r * k_u, ".", ms=1.5, color="C3", label=f"paper's model (RMS {g0.rms * k_u:.3g} {unit})")
        if best is not None:
            g = best["_group"]
            ax.plot(xs[: len(g.r)], g.r[: len(xs)] * k_u, ".", ms=1.5, color="C0",
                    label=f"with {best['effect']} (RMS {g.rms * k_u:.3g} {unit})")
        ax.plot(xs, g0.sigma * k_u, "-", color="k", lw=0.5, label="noise level (±)")
        ax.plot(xs, -g0.sigma * k_u, "-", color="k", lw=0.5)
        if lim is not None:
            ax.set_xlim(*lim)
        ax.set(xlabel="$t$ (s)" if ff else f"{g0.name} residual index", ylabel=f"residual ({unit})")
    axes[0].set_title(f"{g0.name} residual (force / k for free flight), whole recording (top) and zoom")
    if g0.name == "impulse_shape" and best is not None:
        impulse_pulses(folder, ctx, best, fmt)
    fig.tight_layout(pad=0.3, h_pad=0.4)
    shared_legend(fig, axes, ncol=3)
    save(fig, folder / figure_name("residual", fmt))
    gf = ctx.groups["free_flight"]
    c = ctx.wf.centres
    x0, w = ctx.coef["x0"], ctx.coef["omega"]
    fig, ax = plt.subplots(1, 2, figsize=(DOUBLE, 2.2), sharey=True)
    ax[0].plot(ctx.v[c] / (x0 * w), gf.r / gf.sigma, ".", ms=1.5)
    ax[0].set(xlabel=r"$u'$ (velocity, units of $x_0\omega$)", ylabel="residual / noise",
              title="(a) free-flight residual against velocity")
    ax[1].plot((x[c] - ctx.offset[c]) / x0, gf.r / gf.sigma, ".", ms=1.5)
    ax[1].set(xlabel="$u$ (displacement, units of $x_0$)", title="(b) against displacement")
    fig.tight_layout(pad=0.3, w_pad=0.6)
    save(fig, folder / figure_name("where", fmt))


def impulse_pulses(folder, ctx, best, fmt):
    """An accelerometer's impacts: the acceleration about a few impacts (the background fitted and taken
    out, each scaled to a unit jump), with the rigid impact's pulse and the fitted contact's."""
    P = ctx.pulses
    p = best["params"]
    Tc = p["Tc_s"] / ctx.dt
    r1, dv1, st1, shape = P.fit(Tc, int(p.get("shape_modes", 0)))
    order = np.argsort(-np.abs(dv1))[:: max(1, len(dv1) // 6)][:6]
    fig, ax = plt.subplots(1, 1, figsize=(SINGLE, 2.4))
    j = P.offsets
    for n, i in enumerate(order):
        model = P.pulse_at(st1[i], Tc, shape)  # per unit jump, times dt
        amp = dv1[i] / P.dt
        ax.plot(j - st1[i], (r1[i] / amp + model), ".", ms=3, color=f"C{n}")  # the data less the background
        ax.plot(j - st1[i], model, "-", lw=0.7, color=f"C{n}")
    ax.plot([], [], "k.", ms=3, label="recording (background out)")
    ax.plot([], [], "k-", lw=0.7, label=f"contact, {p['Tc_s'] * 1e3:.2g} ms")
    ax.set(xlabel="samples from the contact's start", ylabel="acceleration × dt / jump",
           title=f"impact pulses ({len(dv1)} impacts; rigid: one sample of height 1)")
    ax.set_xlim(-4, Tc + 6)
    ax.legend(fontsize=6, frameon=False)
    fig.tight_layout(pad=0.3)
    save(fig, folder / figure_name("pulses", fmt))


_SPECIAL_MARKERS = {"fold": "^", "period doubling": "s", "Neimark-Sacker": "D", "grazing": "x", "boundary": "|",
                    "branch point": "*"}


@styled
def bifurcation_diagram(path, panels):
    """Per panel (title, brute rows, orbit segments, orbit specials, analytic segments, analytic specials,
    paper d0): Poincare points x1' vs d0 with continued branches above, lambda_max vs d0 beneath."""
    fig, axes = plt.subplots(2, len(panels), figsize=(DOUBLE, 5.2), sharex="col",
                             gridspec_kw={"height_ratios": [2.2, 1]}, squeeze=False)
    for k, (title, rows, osegs, ospec, asegs, aspec, d0_paper) in enumerate(panels):
        ax, axl = axes[0, k], axes[1, k]
        for start, color in (("limit-cycle", "C0"), ("rest", "C1")):
            xs = [(r[0], v) for r in rows if r[1] == start for v in r[7]]
            if xs:
                ax.plot(*zip(*xs), ".", ms=1.0, mew=0, color=color, alpha=0.6)
                ax.plot([], [], ".", color=color, label=f"simulated from {start}")
            lam = [(r[0], r[3], r[3] - r[4], r[5] - r[3]) for r in rows if r[1] == start and r[3] == r[3]]
            if lam:
                d, l_, lo, hi = zip(*lam)
                axl.errorbar(d, l_, yerr=[lo, hi], fmt=".", color=color, ms=3, lw=0.6)
        for seg in osegs:
            for a, b in zip(seg, seg[1:]):
                ax.plot([a[0], b[0]], [a[1], b[1]], "-" if a[2] and b[2] else "--", color="k", lw=1.0)
        if any(a[2] and b[2] for seg in osegs for a, b in zip(seg, seg[1:])):
            ax.plot([], [], "k-", label="exact orbit, stable")
        if any(not (a[2] and b[2]) for seg in osegs for a, b in zip(seg, seg[1:])):
            ax.plot([], [], "k--", label="exact orbit, unstable")
        for seg in asegs:
            ax.plot(*zip(*seg), ":", color="0.5", lw=1.2)
        if asegs:
            ax.plot([], [], ":", color="0.5", label="analytic (equivalent linearization)")
        for kind, p, x in ospec + aspec:
            ax.plot(p, x, _SPECIAL_MARKERS.get(kind, "o"), color="C3", ms=4, mfc="none")
        for kind, m in _SPECIAL_MARKERS.items():
            if any(s[0] == kind for s in ospec + aspec):
                ax.plot([], [], m, color="C3", mfc="none", label=kind)
        ax.axvline(d0_paper, color="C2", lw=0.8, label="paper's Fig. 9 point")
        axl.axvline(d0_paper, color="C2", lw=0.8)
        ax.set(title=title, ylabel=r"$x_1'$ just after right-wall impacts")
        axl.axhline(0, color="0.6", lw=0.6)
        axl.set(xlabel=D0, ylabel=r"$\lambda_{max}$ (per $\tau$)")
    # one legend for all panels, outside the axes, each entry once
    handles = {}
    for a in axes[0]:
        for h, lab in zip(*a.get_legend_handles_labels()):
            handles.setdefault(lab, h)
    fig.legend(list(handles.values()), list(handles), loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=3)
    fig.tight_layout(pad=0.3)
    save(fig, path)
