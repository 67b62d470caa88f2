"""`impactdamper reproduce`: the paper as a reproducible report (report.md + PNG figures + the CSV behind each).

Each section computes its numbers with the public API (simulate, solve, find_orbit, sweep,
identify), writes a CSV and a figure, and adds text to the report. The conclusions of the paper
are checked one by one against those numbers, with a verdict.

Units: the report states SI values (mm, s, Hz) for the paper's rig (M = 0.56 kg, k = 763 N/m,
x0 = 10 mm) and non-dimensional ones (amplitudes in x0, Omega in units of sqrt(k/M)) elsewhere.
"""
from __future__ import annotations

import csv
import io
import math
import os
import platform
import time
from pathlib import Path

import numpy as np

from .files import write_atomic
from .params import PAPER_RIG, InputError, Params
from .sweep import Progress, grid, sweep

CHIS = (0.8, 0.7, 0.6, 0.5)
RMS = (0.08, 0.10, 0.12, 0.15)
PAPER_OMEGA = {(1.6, 0.08): 0.9484, (0.4, 0.15): 0.9308}


def _csv(path, header, rows):
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows(rows)
    write_atomic(path, buf.getvalue())


def _num(v):
    try:
        return float(v)
    except (TypeError, ValueError):
        return float("nan")


class Report:
    def __init__(self, out: Path, quick: bool, log, fmt="png"):
        self.out, self.quick, self.log, self.fmt = out, quick, log, fmt
        self.lines: list[str] = []
        self.checks: list[tuple] = []
        self.t0 = time.time()
        self.timings = []

    def fig(self, stem):
        """A figure's file name in the report's format."""
        from .plots import figure_name

        return figure_name(stem, self.fmt)

    def add(self, *lines):
        self.lines.extend(lines)

    def stage(self, name):
        self.timings.append((name, time.time()))
        self.log(f"[{time.time() - self.t0:6.1f} s] {name}")

    def check(self, claim, numbers, verdict):
        self.checks.append((claim, numbers, verdict))


def _trend(values, xs):
    """Spearman rank correlation of values against xs (nan when too few points)."""
    from scipy.stats import spearmanr

    v, x = np.asarray(values, float), np.asarray(xs, float)
    ok = np.isfinite(v) & np.isfinite(x)
    if ok.sum() < 3:
        return float("nan")
    return float(spearmanr(x[ok], v[ok]).statistic)


def _verdict_from_fraction(frac):
    if not np.isfinite(frac):
        return "not tested"
    return "holds" if frac >= 0.8 else "holds only on part of the range" if frac >= 0.4 else "does not hold"


# --- sections -------------------------------------------------------------------------------
def uncontrolled(rep: Report):
    from . import plots
    from .analytic import limit_cycle
    from .simulate import power_spectrum, simulate

    rep.stage("uncontrolled oscillator (Table 1, eq. (11), Figs. 5-6)")
    rig = PAPER_RIG
    p = Params(rm=0.0)
    steady = simulate(p, start="limit-cycle", periods=400, keep_series=True)
    build = simulate(p, start="rest", periods=60, measure_fraction=1.0, keep_series=True)
    A1 = limit_cycle(p)["A1"]
    pp = rig.metres(2 * steady.amplitude) * 1e3
    mean = rig.metres(steady.mean) * 1e3
    hz = rig.hertz(steady.Omega)
    table = [("peak-to-peak displacement (mm)", 50, 49.10, pp), ("peak frequency (Hz)", 6, 6, hz),
             ("shift of mean (mm)", -0.30, -0.40, mean)]
    _csv(rep.out / "table1.csv", ["quantity", "experimental", "paper_numerical", "ours"], table)
    t_s = rig.seconds(build.time)
    x_mm = rig.metres(build.x1) * 1e3
    _csv(rep.out / "fig5_time_displacement.csv", ["t_s", "x_mm"], zip(t_s, x_mm))
    f, P = power_spectrum(steady.time, steady.x1)
    f_hz = f * rig.omega / (2 * math.pi)
    _csv(rep.out / "fig6_spectrum.csv", ["f_Hz", "power"], zip(f_hz, P))
    plots.time_and_spectrum(rep.out / rep.fig("fig5_6_uncontrolled"), t_s, x_mm, rig.seconds(steady.time),
                            rig.metres(steady.x1) * 1e3, f_hz, P,
                            "Uncontrolled oscillator, paper's rig")
    rep.add("## 1. The uncontrolled oscillator: Table 1, eq. (11), Figs. 5-6", "",
            "| | experimental | paper, numerical | ours |", "| --- | --- | --- | --- |",
            *[f"| {q} | {e} | {n} | {o:.3f} |" for q, e, n, o in table], "",
            f"Eq. (11): A1 = {A1:.5f} x0 = **{rig.metres(A1) * 1e3:.3f} mm** (peak-to-peak {2 * rig.metres(A1) * 1e3:.3f} mm); "
            "the paper prints 24.671 mm (49.342 mm), which the rounded eq. (12) values do not give (they give ours; "
            "the print needs gamma = 0.008762). Our simulated peak-to-peak is within "
            f"{abs(pp - 2 * rig.metres(A1) * 1e3) / (2 * rig.metres(A1) * 1e3) * 100:.2f} % of eq. (11). "
            f"The mean shift equals first-order averaging, beta A1^2/2 = {rig.metres(p.beta * A1**2 / 2) * 1e3:.3f} mm, "
            "close to the experiment's -0.30 mm; the paper's numerical -0.40 mm is not reproduced by eq. (6) with the "
            "eq. (12) values.", "",
            f"![uncontrolled]({rep.fig('fig5_6_uncontrolled')})", "",
            "Data: `table1.csv`, `fig5_time_displacement.csv`, `fig6_spectrum.csv`.", "")
    rep.check("Uncontrolled: peak-to-peak about 49-50 mm at 6 Hz (Table 1)",
              f"ours {pp:.2f} mm at {hz:.3f} Hz", "holds" if abs(pp - 49.10) < 1.0 and abs(hz - 6) < 0.5 else "does not hold")
    return steady


def _what_the_motion_is(p, r):
    """Classification (and exponent) of the motion continuing from a simulation's end, and, when
    periodic, its exact orbit with the section distance that shows the motion is that orbit."""
    from .lyapunov import motion_from
    from .orbit import find_orbit, guess_from_simulation, is_on_orbit, section_distance
    from .params import InputError

    m = motion_from(p, *r.final)
    txt = m.describe()
    if m.cls != "periodic":
        return txt
    try:
        pat, u = guess_from_simulation(p)
        o = find_orbit(p, pat, guess=u)
        if not o.converged:
            return f"{txt}; shooting did not converge"
        dist = section_distance(p, o, r.final[0])
    except InputError as exc:
        return f"{txt}; no exact orbit ({exc})"
    mx = max(abs(complex(*z)) for z in o.multipliers)
    return (f"{txt}; exact orbit {o.pattern}, Omega {o.Omega:.6f}, {'stable' if o.stable else 'unstable'} "
            f"(max |multiplier| {mx:.3f}); section distance {dist:.2g}: "
            + ("the motion is this orbit" if is_on_orbit(dist, o) else "the motion is NOT this orbit"))


def fig9(rep: Report):
    from . import plots
    from .simulate import power_spectrum, simulate

    rep.stage("Fig. 9: two controlled cases")
    rows, panels = [], []
    for (d0, rm), om_paper in PAPER_OMEGA.items():
        p = Params(d0=d0, rm=rm, chi=0.8)
        r = simulate(p, periods=400, keep_series=True)
        f, P = power_spectrum(r.time, r.x1)
        n = 12 * 64
        _csv(rep.out / f"fig9_d0_{d0}_rm_{rm}.csv", ["tau", "x1"], zip(r.time[-n:], r.x1[-n:]))
        _csv(rep.out / f"fig9_spectrum_d0_{d0}_rm_{rm}.csv", ["Omega", "power"], zip(f, P))
        orbit_txt = _what_the_motion_is(p, r)
        rows.append((d0, rm, r.Omega, om_paper, r.Ac_over_Au, r.pattern, orbit_txt))
        panels.append((rf"$d_0$ = {d0}, $r_m$ = {rm}: $\Omega$ = {r.Omega:.4f} (paper {om_paper})", r.time[-n:], r.x1[-n:], f, P))
    plots.fig9(rep.out / rep.fig("fig9_controlled"), panels)
    rep.add("## 2. Fig. 9: time series and power spectra with the damper (chi = 0.8)", "",
            "| d0 | rm | Omega (ours) | Omega (paper) | Ac/Au | impact pattern | what the motion is |",
            "| --- | --- | --- | --- | --- | --- | --- |",
            *[f"| {d0} | {rm} | {om:.4f} | {omp} | {ac:.3f} | {pat or '-'} | {_cell(txt)} |" for d0, rm, om, omp, ac, pat, txt in rows],
            "", f"![fig9]({rep.fig('fig9_controlled')})", "",
            "Omega is the interpolated spectral peak of the last quarter of a 400-period run from the limit-cycle start. "
            "What the motion is: the largest Lyapunov exponent (variational equations with saltation matrices, "
            "95 % batch-means CI) over the next 1000 periods, and, where the walls repeat, the exact orbit shot from "
            "the motion and the distance between the motion's right-wall post-impact states and the orbit's "
            "(the motion is the orbit only when that distance is ~0).",
            "Data: `fig9_*.csv`.", "")
    for d0, rm, om, omp, *_ in rows:
        rep.check(f"Omega = {omp} at d0 = {d0}, rm = {rm}, chi = 0.8 (Fig. 9)", f"ours {om:.4f} ({(om - omp) / omp * 100:+.2f} %)",
                  "holds" if abs(om - omp) / omp < 0.01 else "does not hold")


def ac_grid(rep: Report):
    """Figs. 10-11 extended to all chi and rm: analytic, numeric (two starts), exact orbits."""
    from . import plots

    step = 0.2 if rep.quick else 0.05
    periods = 200 if rep.quick else 400
    d0s = [round(v, 4) for v in np.arange(0.2, 2.4 + 1e-9, step)]
    rep.stage(f"Figs. 10-11: {len(d0s)} d0 x {len(RMS)} rm x {len(CHIS)} chi, analytic + numeric (2 starts) + orbits")
    cases = grid(d0s, RMS, CHIS)
    ana = sweep(cases, "analytic", progress=Progress("analytic"))
    num = sweep(grid(d0s, RMS, CHIS, ("limit-cycle", "rest")), "numeric", periods=periods, progress=Progress("numeric"))
    orb = sweep(cases, "orbit", progress=Progress("orbit"))
    rows = ana + num + orb
    from .sweep import write_csv

    write_csv(rep.out / "fig10_11_grid.csv", rows)
    plots.ac_grid(rep.out / rep.fig("fig10_11_ac_au"), rows, CHIS, RMS)
    rep.add("## 3. Figs. 10-11: A_c/A_u against d0, all chi and r_m", "",
            f"Grid: d0 = {d0s[0]}..{d0s[-1]} step {step}, rm in {RMS}, chi in {CHIS}; numeric runs {periods} periods, "
            "last quarter measured, from the limit-cycle start and from rest. Exact two-impact orbits (RL) by shooting "
            "from the analytic solution; filled markers stable, open markers unstable.", "",
            f"![Ac/Au]({rep.fig('fig10_11_ac_au')})", "", "Data: `fig10_11_grid.csv` (one row per case and method, with status).", "")
    return ana, num, orb, d0s


def _series(rows, chi, rm, method, start=None, key="Ac_over_Au", where=None):
    out = {}
    for r in rows:
        if r["method"] != method or r["chi"] != chi or r["rm"] != rm:
            continue
        if start is not None and r["start"] != start:
            continue
        if where is not None and not where(r):
            continue
        out[r["d0"]] = _num(r[key])
    return out


def _two_per_cycle(r):
    """A numeric run with about two impacts per cycle (the paper's regime), regular or not."""
    return r["status"] == "ok" and 1.8 <= _num(r["impacts_per_cycle"]) <= 2.2


def _cell(text):
    return str(text).replace("|", "\\|")


def two_impact_ranges(rep: Report, ana, num, orb):
    rep.stage("range of d0 with two impacts per cycle")
    table = []
    for chi in CHIS:
        for rm in RMS:
            sim = sorted(_series(num, chi, rm, "numeric", "limit-cycle", where=_two_per_cycle))
            an = sorted(_series(ana, chi, rm, "analytic", where=lambda r: r["status"] == "converged"))
            st = sorted(_series(orb, chi, rm, "orbit", where=lambda r: r["stable"] is True))
            table.append((chi, rm, sim, an, st))

    def span(ds):
        return f"{min(ds):.2f}-{max(ds):.2f} ({len(ds)} pts)" if ds else "none"

    rep.add("## 4. Where two impacts per cycle occur", "",
            "Numerical: the steady motion from the limit-cycle start has 1.8-2.2 impacts per cycle (the paper's regime; "
            "mostly not a strictly repeating RL pattern, see section 2). Analytic: a valid two-impact solution exists. Stable orbit: the exact RL orbit exists and "
            "its multipliers are inside the unit circle.", "",
            "| chi | rm | numerical (about 2 impacts/cycle) | analytic (valid) | exact RL orbit stable |", "| --- | --- | --- | --- | --- |",
            *[f"| {c} | {r} | {span(s)} | {span(a)} | {span(o)} |" for c, r, s, a, o in table], "")
    _csv(rep.out / "two_impact_ranges.csv", ["chi", "rm", "numeric_RL_d0", "analytic_valid_d0", "stable_orbit_d0"],
         [(c, r, " ".join(map(str, s)), " ".join(map(str, a)), " ".join(map(str, o))) for c, r, s, a, o in table])
    return table


def conclusions(rep: Report, ana, num, orb, ranges):
    rep.stage("checking the paper's conclusions")
    # asymmetry
    asym = [abs(_num(r["tau1"]) - math.pi / _num(r["Omega"])) for r in ana if r["status"] == "converged"]
    frac = float(np.mean(np.array(asym) < 0.1)) if asym else float("nan")
    rep.check("Two impacts per cycle are nearly symmetric: |tau1 - pi/Omega| < 0.1 (analytical)",
              f"{frac * 100:.0f} % of {len(asym)} valid analytic solutions; max {max(asym):.3f}" if asym else "no solutions",
              _verdict_from_fraction(frac))
    # amplitude trends: with d0 (decreasing), rm (decreasing), chi (decreasing when chi decreases)
    neg_d0 = []
    for chi in CHIS:
        for rm in RMS:
            s = _series(num, chi, rm, "numeric", "limit-cycle")
            neg_d0.append(_trend(list(s.values()), list(s.keys())))
    nd = np.array(neg_d0)
    frac = float(np.mean(nd[np.isfinite(nd)] < -0.3))
    rep.check("Ac/Au decreases with increasing d0 (numerical, limit-cycle start)",
              f"Spearman rho(d0, Ac/Au) < -0.3 in {frac * 100:.0f} % of the 16 (chi, rm) series; median rho {np.nanmedian(nd):+.2f}",
              _verdict_from_fraction(frac))

    def mean_ac(rows, method, chi=None, rm=None, start="limit-cycle"):
        v = [_num(r["Ac_over_Au"]) for r in rows if r["method"] == method and (chi is None or r["chi"] == chi)
             and (rm is None or r["rm"] == rm) and (start is None or r["start"] == start)]
        v = [x for x in v if np.isfinite(x)]
        return float(np.mean(v)) if v else float("nan")

    by_rm = [mean_ac(num, "numeric", rm=rm) for rm in RMS]
    rep.check("Ac/Au decreases with higher rm (numerical, mean over d0 and chi)",
              ", ".join(f"rm {rm}: {v:.3f}" for rm, v in zip(RMS, by_rm)),
              "holds" if all(np.diff(by_rm) < 0) else "holds only on part of the range" if by_rm[-1] < by_rm[0] else "does not hold")
    by_chi = [mean_ac(num, "numeric", chi=chi) for chi in CHIS]
    rep.check("Ac/Au decreases with lower chi (numerical, mean over d0 and rm)",
              ", ".join(f"chi {c}: {v:.3f}" for c, v in zip(CHIS, by_chi)),
              "holds" if all(np.diff(by_chi) < 0) else "holds only on part of the range" if by_chi[-1] < by_chi[0] else "does not hold")
    # analytic vs numeric discrepancy trends
    disc = {}
    for chi in CHIS:
        for rm in RMS:
            a = _series(ana, chi, rm, "analytic", where=lambda r: r["status"] == "converged")
            n = _series(num, chi, rm, "numeric", "limit-cycle", where=lambda r: r["status"] == "ok")
            for d0 in a:
                if d0 in n and np.isfinite(n[d0]):
                    disc[(chi, rm, d0)] = abs(a[d0] - n[d0])
    if disc:
        by_chi_d = [np.mean([v for (c, r, d), v in disc.items() if c == chi] or [np.nan]) for chi in CHIS]
        by_rm_d = [np.mean([v for (c, r, d), v in disc.items() if r == rm] or [np.nan]) for rm in RMS]
        rho_d0 = _trend(list(disc.values()), [k[2] for k in disc])
        rep.check("Analytical and numerical results are close for high chi, low rm and large d0; the discrepancy "
                  "grows with lower chi, higher rm and lower d0",
                  f"over the {len(disc)} cases with a valid analytic solution (whatever the simulated impact count): "
                  "mean |analytic - numeric| in Ac/Au by chi " + ", ".join(f"{c}: {v:.3f}" for c, v in zip(CHIS, by_chi_d))
                  + "; by rm " + ", ".join(f"{r}: {v:.3f}" for r, v in zip(RMS, by_rm_d))
                  + f"; Spearman rho(d0, discrepancy) {rho_d0:+.2f}",
                  "holds" if (by_chi_d[0] <= by_chi_d[-1] and by_rm_d[0] <= by_rm_d[-1] and rho_d0 < 0)
                  else "holds only on part of the range" if (by_chi_d[0] <= by_chi_d[-1] or by_rm_d[0] <= by_rm_d[-1])
                  else "does not hold")
    # how common the paper's regime is in simulation
    ipc = np.array([_num(r["impacts_per_cycle"]) for r in num if r["start"] == "limit-cycle" and r["status"] == "ok"])
    two = float(np.mean((ipc >= 1.8) & (ipc <= 2.2))) if len(ipc) else float("nan")
    rep.check("Over a range of d0 the steady motion has two impacts per cycle (the regime the paper studies)",
              f"{two * 100:.0f} % of {len(ipc)} simulated cases have 1.8-2.2 impacts per cycle; "
              f"{np.mean((ipc > 2.5) & (ipc < 3.5)) * 100:.0f} % have about 3, {np.mean(ipc < 1.5) * 100:.0f} % fewer than 1.5",
              "holds" if two > 0.3 else "holds only on part of the range" if two > 0.05 else "does not hold")
    # span of two-impact d0
    spans = {(c, r): len(s) for c, r, s, _, _ in ranges}
    rm_trend = [np.mean([spans[(c, r)] for c in CHIS]) for r in RMS]
    chi_trend = [np.mean([spans[(c, r)] for r in RMS]) for c in CHIS]
    rep.check("The span of d0 with two impacts per cycle shrinks with higher rm and lower chi (numerical)",
              "mean number of d0 grid points with about two impacts per cycle, by rm " + ", ".join(f"{r}: {v:.1f}" for r, v in zip(RMS, rm_trend))
              + "; by chi " + ", ".join(f"{c}: {v:.1f}" for c, v in zip(CHIS, chi_trend)),
              "holds" if rm_trend[0] >= rm_trend[-1] and chi_trend[0] >= chi_trend[-1] and max(rm_trend) > 0
              else "does not hold" if max(rm_trend) == 0 else "holds only on part of the range")
    # stability of the analytic two-impact orbit
    conv = [r for r in orb if r["status"] == "converged"]
    stable = [r for r in conv if r["stable"] is True]
    rep.check("The analytical two-impact solution is the motion the simulation shows (the paper's check against ode45)",
              f"of {len(conv)} exact RL orbits found from the analytic solution, {len(stable)} are stable; "
              "the others are unstable, so the simulated motion is a different one there",
              "does not hold" if len(stable) < 0.2 * max(1, len(conv)) else
              "holds only on part of the range" if len(stable) < 0.8 * len(conv) else "holds")
    # mechanism switch: at low rm lower chi (Al-Al, 0.6) damps more than steel (0.7); at high rm the reverse
    low = (mean_ac(num, "numeric", chi=0.6, rm=0.08), mean_ac(num, "numeric", chi=0.7, rm=0.08))
    high = (mean_ac(num, "numeric", chi=0.6, rm=0.15), mean_ac(num, "numeric", chi=0.7, rm=0.15))
    rep.check("Mechanism switch (experiments): at low rm Al-Al (chi 0.6) controls better than steel (0.7), at high rm "
              "steel controls better",
              f"rm 0.08: Ac/Au {low[0]:.3f} (chi 0.6) vs {low[1]:.3f} (0.7); rm 0.15: {high[0]:.3f} vs {high[1]:.3f} (model)",
              "holds" if low[0] < low[1] and high[1] < high[0] else
              "holds only on part of the range" if low[0] < low[1] or high[1] < high[0] else "does not hold")
    # coexistence: rest vs limit-cycle starts
    diff = []
    for r in num:
        if r["start"] == "rest":
            for q in num:
                if q["start"] == "limit-cycle" and (q["d0"], q["rm"], q["chi"]) == (r["d0"], r["rm"], r["chi"]):
                    diff.append(abs(_num(q["Ac_over_Au"]) - _num(r["Ac_over_Au"])))
    big = int(np.sum(np.array(diff) > 0.1))
    rep.add("## 5. The paper's conclusions, checked", "", "| claim | numbers | verdict |", "| --- | --- | --- |",
            *[f"| {_cell(c)} | {_cell(n)} | **{v}** |" for c, n, v in rep.checks], "",
            f"Not in the paper: the steady state depends on the start. In {big} of {len(diff)} grid cases the runs from "
            "rest and from the limit-cycle start settle to Ac/Au values more than 0.1 apart (coexisting attractors); "
            "the figure shows both starts.", "")


def chi_sensitivity(rep: Report):
    from . import plots

    step = 0.2 if rep.quick else 0.1
    periods = 200 if rep.quick else 400
    d0s = [round(v, 4) for v in np.arange(0.2, 2.4 + 1e-9, step)]
    rep.stage("sensitivity to chi: bands of +-0.05 around 0.7 and 0.6")
    chis = (0.55, 0.6, 0.65, 0.7, 0.75)
    num = sweep(grid(d0s, RMS, chis), "numeric", periods=periods, progress=Progress("chi bands (numeric)"))
    ana = sweep(grid(d0s, RMS, chis), "analytic", progress=Progress("chi bands (analytic)"))
    from .sweep import write_csv

    write_csv(rep.out / "chi_sensitivity.csv", num + ana)
    widths = plots.chi_bands(rep.out / rep.fig("chi_sensitivity"), num + ana, RMS, d0s)
    rep.add("## 6. Sensitivity to chi (the paper's main source of error)", "",
            "Bands: Ac/Au for chi in [0.65, 0.75] (steel-steel, nominal 0.7) and [0.55, 0.65] (Al-Al, nominal 0.6); "
            "numeric from the limit-cycle start and analytic.", "", f"![chi bands]({rep.fig('chi_sensitivity')})", "",
            "Mean band width in Ac/Au (numeric): " + ", ".join(f"{k}: {v:.3f}" for k, v in widths.items()), "",
            "Data: `chi_sensitivity.csv`.", "")


def identification(rep: Report):
    from . import integrator as ig
    from . import plots
    from .identify import identify, model_vs_measurement
    from .recording import load_recording, write_recording

    rep.stage("friction identification: synthetic recordings and the real sliding recording")
    rig = PAPER_RIG
    p = Params(rm=0.0)
    rows = []
    rng = np.random.default_rng(7)
    for fs in (256.0, 2000.0):
        dt = rig.omega / fs  # tau per sample
        n = int(16 * fs)
        out = ig.integrate(np.array([3.0, 0.0, 0.0, 0.0]), ig.NO_DAMPER, n * dt, 0.0, dt, n,
                           np.array(p.kernel_args), 1e-11, 1e-13, 0.05, 1, 10**8, 0.0)
        t = np.arange(n) / fs
        X = rig.x0 * (1 + out[0][:, 0]) + 2e-5 * rng.standard_normal(n)
        X[rng.choice(n, 8, replace=False)] += 5e-3
        stem = rep.out / "recordings" / f"synthetic_{int(fs)}Hz"
        write_recording(stem, t, X, {"primary_mass_kg": rig.M, "spring_stiffness_N_per_m": rig.k,
                                     "source": "simulated by impactdamper reproduce: eq. (6), eq. (12) values, "
                                               "noise 0.02 mm, 8 spikes of 5 mm"})
        fit = identify(load_recording(stem.with_suffix(".csv")))
        for m in ("paper", "weak_form"):
            f = fit["methods"][m]
            rows.append((int(fs), m, f["alpha"], f["beta"], f["gamma"], f["x0"] * 1e3, f["fit_error"]))
    _csv(rep.out / "identification_synthetic.csv", ["fs_Hz", "method", "alpha", "beta", "gamma", "x0_mm", "fit_error"], rows)

    def err(v, true):
        return f"{v:.4g} ({(v - true) / abs(true) * 100:+.1f} %)"

    rep.add("## 7. Identifying friction from recordings", "",
            "Synthetic recordings (16 s from a 3 x0 start decaying onto the cycle; noise 0.02 mm; 8 spikes of 5 mm), "
            "true alpha = -0.04, beta = -0.0099, gamma = 0.0088, x0 fitted:", "",
            "| fs | method | alpha | beta | gamma | x0 (mm) | fit error |", "| --- | --- | --- | --- | --- | --- | --- |",
            *[f"| {fs} Hz | {m} | {err(a, -0.04)} | {err(b, -0.0099)} | {err(g, 0.0088)} | {x0:.4f} | {fe:.4f} |"
              for fs, m, a, b, g, x0, fe in rows], "",
            "The paper's method (backward differences at 256 Hz) is biased in alpha by about -omega h = "
            f"{-rig.omega / 256:.3f}: a backward difference estimates the velocity half a step late, which reads as "
            "negative damping. The weak form integrates the equation against smooth test functions and never "
            "differentiates twice. Fit error: RMS of one-period model predictions restarted from the measured state, "
            "over the RMS of the oscillation.", "")
    from .paths import stickslip_data

    mat = stickslip_data() / "k168Nm_v4300.mat"
    if not mat.exists():  # shipped with the package; missing only from a broken install or a wrong $IMPACTDAMPER_DATA
        raise InputError(f"{mat}: the recording shipped in data/stickslip/ is missing (a broken install, or "
                         "$IMPACTDAMPER_DATA points elsewhere)")
    from .convert import colas2019

    csv_path, _ = colas2019(mat, rep.out / "recordings")
    rec = load_recording(csv_path)
    fit = identify(rec)
    t, meas, model = model_vs_measurement(rec, fit, periods=4)
    plots.plot_identification(rep.out / rep.fig("identify_k168Nm_v4300"), t, meas, model, fit)
    _csv(rep.out / "identify_k168Nm_v4300.csv", ["t_s", "measured_m", "model_m"], zip(t, meas, model))
    m = fit["methods"]
    rep.add("### Real data: `k168Nm_v4300.mat` (sliding, k = 168 N/m, V = 4.3 mm/s)", "",
            "Data: J. Colas, N. Pustelnik, C. Oliver, P. Abry, J.-C. Geminard, V. Vidal, 'Nonlinear denoising for "
            "solid friction dynamics characterization', Physical Review E (2019); repository npusteln/stickslip "
            "(N. Pustelnik, V. Vidal, ENS de Lyon), licence CeCILL-B. Converted with `impactdamper convert colas2019` "
            "(X = Fnorm m g / k, m = 30.7 g).", "",
            "| method | alpha | beta | gamma | x0 (mm) | omega (rad/s) | fit error |", "| --- | --- | --- | --- | --- | --- | --- |",
            *[f"| {k} | {m[k]['alpha']:.4g} | {m[k]['beta']:.4g} | {m[k]['gamma']:.4g} | {m[k]['x0'] * 1e3:.4f} | "
              f"{m[k]['omega']:.1f} | {m[k]['fit_error']:.3f} |" for k in ("paper", "weak_form")], "",
            f"{fit['spikes_removed']} spikes removed. " + " ".join("Warning: " + w + "." for w in fit["warnings"]) + " The oscillation is small "
            f"(about {fit['measured_half_peak_to_peak_m'] * 1e3:.3f} mm about a wandering offset) and its velocity reaches the "
            "drive speed, so the slider nearly sticks: a cubic Taylor series of friction about the drive speed "
            "describes it only roughly (fit error near 1 means one-period predictions are as far off as the "
            "oscillation is large).", "", f"![identify]({rep.fig('identify_k168Nm_v4300')})", "")


def bifurcation_section(rep: Report):
    """Bifurcation diagrams (chi = 0.8, rm = 0.08 and 0.15), lambda_max beneath, basin stability."""
    from . import plots
    from .bifurcation import analytic_branch, basin_stability, brute_force, orbit_branch
    from .lyapunov import short_pattern

    rep.stage("bifurcation diagrams")
    step = 0.4 if rep.quick else 0.1
    d0s = [round(0.2 + i * step, 10) for i in range(int(math.floor(2.2 / step + 1e-9)) + 1)]
    # continuation starts: the RL orbit from the analytic solution at the paper's d0 (rm 0.08), the
    # orbit the simulation settles to at the paper's d0 (rm 0.15, RRRLLL)
    cases = [(0.08, 1.6, "RL", None), (0.15, 0.4, "RRRLLL", [1.876126, 1.328438, 0.293482])]
    steps = 40 if rep.quick else 150
    panels, lines, csv_rows = [], [], []
    for rm, d0_paper, pattern, guess in cases:
        rows = brute_force(rm, 0.8, d0s)
        osegs, ospec = orbit_branch(rm, 0.8, d0_paper, 0.2, 2.4, pattern, guess, max_steps=steps)
        asegs, aspec = analytic_branch(rm, 0.8, 1.6 if rm == 0.08 else 1.0, 0.2, 2.4, max_steps=steps)
        panels.append((rf"$\chi$ = 0.8, $r_m$ = {rm} (paper's Fig. 9 point: $d_0$ = {d0_paper})", rows, osegs, ospec,
                       asegs, aspec, d0_paper))
        csv_rows += [(rm, *r[:7], " ".join(f"{v:.6g}" for v in r[7])) for r in rows]
        pt = [r for r in brute_force(rm, 0.8, [d0_paper])]
        for r in pt:
            what = (f"periodic, {short_pattern(r[6])}" if r[2] == "periodic" else r[2])
            lines.append(f"| {rm} | {d0_paper} | {r[1]} | {what} | {r[3]:+.4f} ({r[4]:+.4f} .. {r[5]:+.4f}) |")
        for kind, p, _ in ospec:
            lines.append(f"| {rm} | {p:.7f} | (continued {pattern} orbit) | {kind} | |")
    plots.bifurcation_diagram(rep.out / rep.fig("bifurcation_chi_0.8"), panels)
    _csv(rep.out / "bifurcation_chi_0.8.csv",
         ["rm", "d0", "start", "class", "lambda_max", "ci_low", "ci_high", "pattern", "x1dot_section"], csv_rows)
    basins = basin_stability(0.15, 0.8, d0s[::4] if not rep.quick else d0s[:2], n_starts=4 if rep.quick else 8)
    brows = [f"| {d0} | {g['class']}{' ' + short_pattern(g['pattern']) if g['pattern'] else ''} | "
             f"{g['Ac_over_Au_range'][0]:.3f}{'' if g['class'] == 'periodic' else ' .. %.3f' % g['Ac_over_Au_range'][1]} | "
             f"{g['lyapunov']:+.4f} | {g['fraction']:.2f} | {'yes' if g['limit_cycle_start'] else ''} |"
             for d0, gs in basins for g in gs]
    rep.add("## Bifurcation diagrams, Lyapunov exponents and basins (chi = 0.8)", "",
            "Dots: x1' just after each right-wall impact over the last 300 periods of runs from the limit-cycle "
            "start (blue) and from rest (orange), after 200 periods of transient, d0 every " + f"{step}. Lines: exact "
            "orbits continued in d0 by pseudo-arclength (solid stable, dashed unstable) with their special points "
            "(fold, period doubling, Neimark-Sacker, grazing; red), and the analytic two-impact branch (grey, "
            "dotted; no stability: equivalent linearization). Beneath: lambda_max (variational equations and "
            "saltation matrices, 95 % batch-means CI; two trajectories where the motion has chatter). Green line: "
            "the paper's Fig. 9 point.", "", f"![bifurcation]({rep.fig('bifurcation_chi_0.8')})", "",
            "| rm | d0 | start | what the motion is | lambda_max (95 % CI) |", "| --- | --- | --- | --- | --- |",
            *lines, "",
            "Basin stability at rm = 0.15: starts x1, x1' uniform in [-A1, A1], x2 - x1 uniform in (-d0, d0), "
            "x2' = 0 (seeded); periodic attractors told apart by their section states; chaotic motions are "
            "grouped as one (their extent, half peak-to-peak over 100 periods, fluctuates too much to tell chaotic "
            "attractors apart; its range is given); the fraction is over the random starts, and the last column says where the paper's "
            "limit-cycle start goes.", "",
            "| d0 | attractor | Ac/Au | lambda_max | fraction | limit-cycle start |", "| --- | --- | --- | --- | --- | --- |",
            *brows, "", "Data: `bifurcation_chi_0.8.csv`.", "")


def reproduce(out="reproduction", quick=False, log=print, fmt="png") -> Path:
    from .plots import figure_name

    figure_name("x", fmt)  # a bad format fails before any work
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rep = Report(out, quick, log, fmt)
    uncontrolled(rep)
    fig9(rep)
    bifurcation_section(rep)
    ana, num, orb, d0s = ac_grid(rep)
    ranges = two_impact_ranges(rep, ana, num, orb)
    conclusions(rep, ana, num, orb, ranges)
    chi_sensitivity(rep)
    identification(rep)
    elapsed = time.time() - rep.t0
    head = ["# Zinjade & Mallik (2007), reproduced", "",
            f"`impactdamper reproduce{' --quick' if quick else ''}`; {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; "
            f"{elapsed:.0f} s on {os.cpu_count()} cores ({platform.platform()}).", "",
            "P.B. Zinjade, A.K. Mallik, 'Impact damper for controlling friction-driven oscillations', J. Sound and "
            "Vibration (2007). Non-dimensional quantities as in the paper (x in x0, time in 1/omega); SI values for "
            "the paper's rig (M = 0.56 kg, k = 763 N/m, x0 = 10 mm).", "",
            "Where the print differs from the derivation: eqs. (6) and (13a) have u^2, u^3 for u'^2, u'^3; "
            "eqs. (25)-(26) have x1* for x1*'; eq. (26) has the upper limit 2 pi/Omega_1 (`impactdamper derive --report`).",
            ""]
    write_atomic(out / "report.md", "\n".join(head + rep.lines) + "\n")
    log(f"[{elapsed:6.1f} s] wrote {out / 'report.md'}")
    return out / "report.md"
