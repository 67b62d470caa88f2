"""Figures of a design study: the Pareto front, the objective over (rm, d0) per material, and the
amplitude distribution of the recommended design against the paper's pick on fresh samples."""
from __future__ import annotations

import numpy as np

from .plots import DOUBLE, SINGLE, plt, save, styled


@styled
def plot_pareto(path, result):
    """Every feasible design (dots), each material's Pareto front (line: no lighter design of that material
    has a lower quantile) and the recommended design (hollow star)."""
    from .design import pareto_front

    p = result["problem"]
    q = int(round(100 * p.quantile))
    g = p.rig.M * 1e3
    fig, ax = plt.subplots(figsize=(SINGLE, 2.4))
    summaries = result["optimisation"]["summaries"]
    for i, m in enumerate(p.materials):
        mine = [s for s in summaries if s["material"] == m.name and s["feasible"]]
        if not mine:
            continue
        ax.plot([s["rm"] * g for s in mine], [s["amplitude_q"] for s in mine], ".", ms=3, color=f"C{i}", alpha=0.35)
        front = pareto_front(mine)
        ax.plot([s["rm"] * g for s in front], [s["amplitude_q"] for s in front], "-o", ms=3, color=f"C{i}",
                label=rf"{m.name}, $\chi$ = {m.chi_mean:g} $\pm$ {m.chi_sd:g}")
    w = result["winner"]
    ax.plot([w.rm * g], [result["optimisation"]["best"]["amplitude_q"]], "*", ms=10, mfc="none", mec="k", mew=0.8,
            zorder=5, label="recommended")
    ax.set(xlabel="secondary mass $m$ (g)", ylabel=rf"{q} % quantile of $A_c/A_u$")
    ax.legend(loc="lower left", bbox_to_anchor=(0.0, 1.02), ncol=1, borderaxespad=0)
    return save(fig, path) or path


@styled
def plot_distribution(path, result):
    p = result["problem"]
    fig, ax = plt.subplots(figsize=(SINGLE, 2.4))
    for i, v in enumerate(result["verification"]):
        a = np.sort(np.where(np.isfinite(v["evaluation"].amplitude), v["evaluation"].amplitude, np.nan))
        a = a[np.isfinite(a)]
        d = v["design"]
        label = ("recommended" if i == 0 else "paper's pick") + rf": {d.material}, $r_m$ = {d.rm:.3g}, $d_0$ = {d.d0:.3g}"
        ax.step(a, np.arange(1, len(a) + 1) / len(a), where="post", color="k" if i == 0 else f"C{i}", label=label)
    ax.axhline(p.quantile, color="0.6", lw=0.6, ls=":")
    ax.set(xlabel="$A_c/A_u$ (fresh samples)", ylabel="fraction of runs below")
    fig.legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), frameon=False)
    return save(fig, path) or path


@styled
def plot_maps(path, result):
    p = result["problem"]
    n = len(p.materials)
    fig, axes = plt.subplots(1, n, figsize=(DOUBLE, 2.6), squeeze=False, sharey=True)
    q = int(round(100 * p.quantile))
    sc = None
    for ax, m in zip(axes[0], p.materials):
        ss = [s for s in result["optimisation"]["summaries"] if s["material"] == m.name]
        val = np.array([min(s["amplitude_q"], 1.5) for s in ss])
        sc = ax.scatter([s["d0"] for s in ss], [s["rm"] for s in ss], c=val, s=14, cmap="viridis", vmin=0,
                        vmax=max(1.0, float(np.nanmax(val)) if len(val) else 1.0))
        bad = [s for s in ss if not s["feasible"]]
        if bad:
            ax.plot([s["d0"] for s in bad], [s["rm"] for s in bad], "x", color="C3", ms=4)
        ax.set(title=rf"{m.name} ($\chi$ = {m.chi_mean:g})", xlabel="$d_0$")
        axes[0][0].set_ylabel("$r_m$")
    if sc is not None:
        cb = fig.colorbar(sc, ax=axes[0].tolist(), shrink=0.9)
        cb.set_label(rf"{q} % quantile of $A_c/A_u$")
    return save(fig, path) or path
