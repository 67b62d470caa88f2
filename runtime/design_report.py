"""What `impactdamper design` writes: the text summary, a JSON-able result, CSVs and figures.

SI at this boundary: secondary mass in kg (m = rm M), clearance in mm (d = 2 d0 x0), amplitudes in mm,
impact speeds in m/s, impacts per second, from the rig in use (the rig sheet, or the paper's rig).
"""
from __future__ import annotations

import csv
import io
import math

import numpy as np

from .design import Problem
from .files import write_atomic


def _si(problem: Problem, rm, d0):
    r = problem.rig
    return dict(secondary_mass_kg=rm * r.M, clearance_mm=2 * d0 * r.x0 * 1e3)


def _rate_per_s(problem, per_tau):
    return per_tau * problem.rig.omega if math.isfinite(per_tau) else float("inf")


def summary_rows(result) -> list:
    """One row per evaluated design (CSV), SI beside non-dimensional."""
    p = result["problem"]
    rows = []
    for s in sorted(result["optimisation"]["summaries"], key=lambda s: (s["material"], s["rm"], s["d0"])):
        rows.append(dict(material=s["material"], rm_nondim=s["rm"], d0_nondim=s["d0"], **_si(p, s["rm"], s["d0"]),
                         amplitude_q_over_Au=s["amplitude_q"], amplitude_median_over_Au=s["amplitude_median"],
                         amplitude_q_mm=s["amplitude_q"] * p.A_u * p.rig.x0 * 1e3,
                         impact_speed_q_m_per_s=s["impact_speed_q"] * p.rig.x0 * p.rig.omega,
                         impacts_per_s_q=_rate_per_s(p, s["impacts_per_tau_q"]), failed_runs=s["failed"],
                         feasible=s["feasible"]))
    return rows


def _csv(rows):
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    return buf.getvalue()


def to_json(result) -> dict:
    p = result["problem"]
    q = p.quantile

    def ver(v):
        d = v["design"]
        val, lo, hi = v["quantile_ci"]
        e = v["evaluation"]
        return dict(material=d.material, rm=d.rm, d0=d.d0, **_si(p, d.rm, d.d0),
                    failed_runs=int(np.count_nonzero(~np.isfinite(e.amplitude))),
                    failed_status=sorted({st for st, a in zip(e.status, e.amplitude) if not np.isfinite(a)}),
                    amplitude_quantile_over_Au=val, ci95=[lo, hi], amplitude_quantile_mm=val * p.A_u * p.rig.x0 * 1e3,
                    median_over_Au=v["median"], why=v["why"])

    w = result["verification"][0]
    at_bound = [f"{name} is at the {b} end of the range given" for name, val, (lo, hi) in
                (("rm", result["winner"].rm, p.rm_range), ("d0", result["winner"].d0, p.d0_range))
                for b, v in (("lower", lo), ("upper", hi)) if abs(val - v) < 1e-9 and lo < hi]
    verified = {(v["design"].material, v["design"].rm, v["design"].d0): ver(v) for v in result["verification"]}
    win = ver(w)
    paper = {}
    for k, v in result["paper"].items():
        if v is None:
            paper[k] = None
            continue
        d = v["design"]
        pv = verified[(d.material, d.rm, d.d0)]
        paper[k] = dict(material=k, rm=d.rm, d0=d.d0, analytic_Ac_over_Au=v["analytic_Ac_over_Au"], verified=pv,
                        # how much larger the paper's pick's quantile is than the recommended design's
                        quantile_ratio=pv["amplitude_quantile_over_Au"] / win["amplitude_quantile_over_Au"])
    return dict(
        quantile=q, samples=len(result["samples"]), verification_samples=len(result["fresh"]),
        simulations=result["simulations"], rig=dict(M_kg=p.rig.M, k_N_per_m=p.rig.k, x0_m=p.rig.x0),
        A_u_nondim=p.A_u, A_u_mm=p.A_u * p.rig.x0 * 1e3, friction=p.friction, friction_uncertainty=p.friction_rel, starts=list(p.starts),
        materials=[dict(name=m.name, chi_mean=m.chi_mean, chi_sd=m.chi_sd) for m in p.materials],
        recommended=win, paper_pick=paper,
        best_per_material={k: dict(rm=s["rm"], d0=s["d0"], **_si(p, s["rm"], s["d0"]), amplitude_q=s["amplitude_q"])
                           for k, s in result["per_material"].items()},
        pareto=[dict(material=s["material"], rm=s["rm"], d0=s["d0"], amplitude_q=s["amplitude_q"],
                     **_si(p, s["rm"], s["d0"])) for s in result["pareto"]],
        refinement_spacing=result["optimisation"]["spacing"],
        at_bound=at_bound)


def _f(v):
    return "inf (failed runs)" if v is None or not math.isfinite(v) else f"{v:.3f}"


def _failed(v):
    return (f"; {v['failed_runs']} run(s) failed ({', '.join(v['failed_status'])}), counted as worst"
            if v["failed_runs"] else "")


def text(result) -> str:
    j = to_json(result)
    q = int(round(100 * j["quantile"]))
    r = j["recommended"]
    lines = [f"design study: {j['simulations']} simulations ({j['samples']} common samples per design: restitution "
             f"per material, friction +-{100 * j['friction_uncertainty']:.0f} %, starts {', '.join(j['starts'])})",
             f"recommended: {r['material']}, rm = {r['rm']:.4g} (m = {r['secondary_mass_kg'] * 1e3:.1f} g), d0 = "
             f"{r['d0']:.4g} (clearance {r['clearance_mm']:.2f} mm)",
             f"  {q} % amplitude quantile on {j['verification_samples']} fresh samples: A_c/A_u = "
             f"{r['amplitude_quantile_over_Au']:.3f} [{r['ci95'][0]:.3f}, {r['ci95'][1]:.3f}] "
             f"({r['amplitude_quantile_mm']:.2f} mm); median {r['median_over_Au']:.3f}",
             "  by start: " + ", ".join(f"{k} {_f(v)}" for k, v in r["why"]["quantile_by_start"].items())
             + f"; dA/dchi = {r['why']['dA_dchi']:.3f}; runs above A_c/A_u = 0.5: "
               f"{100 * r['why']['large_amplitude_fraction']:.0f} %" + _failed(r)]
    for note in j["at_bound"]:
        lines.append(f"  note: {note}; the optimum may lie beyond it (the Pareto front shows the amplitude quantile "
                     "against secondary mass)")
    if not r["amplitude_quantile_over_Au"] < 1:
        lines.append(f"  note: no design in these ranges brings the {q} % quantile below the uncontrolled amplitude "
                     "A_u: with this friction law an impact damper of this size does not help")
    for name, pick in j["paper_pick"].items():
        if pick is None:
            lines.append(f"paper's pick ({name}): the analytic method has no valid upper-branch solution in the ranges")
            continue
        v = pick["verified"]
        lines.append(f"paper's pick ({name}, smallest analytic A_c/A_u = {pick['analytic_Ac_over_Au']:.3f}): "
                     f"rm = {v['rm']:.4g}, d0 = {v['d0']:.4g}: {q} % quantile {_f(v['amplitude_quantile_over_Au'])} "
                     f"[{_f(v['ci95'][0])}, {_f(v['ci95'][1])}], {pick['quantile_ratio']:.2f} x the recommended; "
                     "by start: " + ", ".join(f"{k} {_f(x)}" for k, x in v["why"]["quantile_by_start"].items())
                     + f"; above 0.5: {100 * v['why']['large_amplitude_fraction']:.0f} %" + _failed(v))
    lines.append(f"best clearance per material (quantile on the {j['samples']} optimisation samples): " + "; ".join(
        f"{k}: rm {s['rm']:.4g}, d0 {s['d0']:.4g} ({s['clearance_mm']:.2f} mm), quantile {_f(s['amplitude_q'])}"
        for k, s in j["best_per_material"].items()))
    failed = [s for s in result["optimisation"]["summaries"] if s["failed"]]
    if failed:
        lines.append(f"{len(failed)} evaluated design(s) had failed runs (safety limits), counted as the worst "
                     "amplitude: quantile inf in designs.csv when they reach the quantile")
    return "\n".join(lines)


def write_outputs(result, out_dir, fmt="png"):
    """designs.csv (every evaluated design), verification.csv (per fresh sample), figures."""
    from pathlib import Path

    out = Path(out_dir)
    write_atomic(out / "designs.csv", _csv(summary_rows(result)))
    rows = []
    for v in result["verification"]:
        e = v["evaluation"]
        for j in range(len(e.amplitude)):
            rows.append(dict(material=e.design.material, rm=e.design.rm, d0=e.design.d0, sample=j, chi=e.chi[j],
                             start=e.start[j], amplitude_over_Au=e.amplitude[j], status=e.status[j]))
    write_atomic(out / "verification.csv", _csv(rows))
    from .design_plots import plot_distribution, plot_maps, plot_pareto

    written = [plot_pareto(out / f"pareto.{fmt}", result), plot_distribution(out / f"distribution.{fmt}", result),
               plot_maps(out / f"maps.{fmt}", result)]
    return [str(out / "designs.csv"), str(out / "verification.csv")] + [str(w) for w in written]
