"""Fill the README's measured numbers from one run, so that they cannot go stale.

The README holds markers `<!--n:KEY-->value<!--/n-->`; each KEY is registered below with the command
that measures it (an `impactdamper` command run with --json, or the test suite, or the machine) and
how to read and format its value. Commands shared by several keys run once. Run from the repository
root (`make readme`):

    python scripts/readme_numbers.py README.md            # run everything, rewrite the markers
    python scripts/readme_numbers.py README.md --only sweep_grid_s,sweep_grid_ok
    python scripts/readme_numbers.py README.md --list     # keys, commands, and which markers exist

Adding a number: put a marker in the README and an entry in REGISTRY (key -> Entry(source, path, fmt)).
Timings are wall-clock seconds of the whole command (start-up included) on the machine named by
the `machine` key; on a shared machine they vary from run to run.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import re
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

MARKER = re.compile(r"<!--n:([A-Za-z0-9_]+)-->(.*?)<!--/n-->", re.S)


@dataclass(frozen=True)
class Entry:
    """source: ('cli', argv...) an impactdamper command with --json; ('pytest',); ('machine',).
    path: keys into the source's JSON (or 'wall_s' for the command's wall time), or a function of the
    whole JSON for a number derived from several fields (a ratio, a list); fmt: str.format."""

    source: tuple
    path: tuple | Callable
    fmt: str = "{}"


BENCH = ("file", "benchmarks/RESULTS.json")  # written by `make bench` (benchmarks/bench.py)
SWEEP_GRID = ("cli", "sweep", "--method", "numeric", "--d0", "0.2:2.4:0.05", "--rm", "0.08,0.1,0.12,0.15",
              "--chi", "0.5,0.6,0.7,0.8", "--out", "{tmp}/grid.csv", "--quiet")
MANY_IMPACTS_SWEEP = ("cli", "sweep", "--d0", "0.01", "--rm", "0.1", "--chi", "0.95", "--out", "{tmp}/many.csv",
                      "--quiet")
MANY_IMPACTS_SIM = ("cli", "simulate", "--d0", "0.01", "--rm", "0.1", "--chi", "0.95")
REPRODUCE_QUICK = ("cli", "reproduce", "--quick", "--out", "{tmp}/reproduction")
REPRODUCE_FULL = ("cli", "reproduce", "--out", "{tmp}/reproduction_full")
SIM_16 = ("cli", "simulate", "--d0", "1.6", "--rm", "0.08", "--chi", "0.8")
SIM_2_01_05 = ("cli", "simulate", "--d0", "2.0", "--rm", "0.1", "--chi", "0.5")
SIM_1_01_07 = ("cli", "simulate", "--d0", "1.0", "--rm", "0.1", "--chi", "0.7")
STARTS_04 = ("cli", "simulate", "--d0", "0.4", "--rm", "0.15", "--chi", "0.8", "--starts", "4")
IDENTIFY_168 = ("cli", "convert", "colas2019", "data/stickslip/k168Nm_v4300.mat", "--out", "{tmp}/m168", "&&",
                "identify", "{tmp}/m168/k168Nm_v4300.csv")
IDENTIFY_1002 = ("cli", "convert", "colas2019", "data/stickslip/k1002Nm_v4300.mat", "--out", "{tmp}/m1002", "&&",
                 "identify", "{tmp}/m1002/k1002Nm_v4300.csv")
DESIGN_PAPER = ("cli", "design", "--out", "{tmp}/design_paper", "--quiet")
DESIGN_REAL = ("cli", "convert", "colas2019", "data/stickslip/k168Nm_v4300.mat", "--out", "{tmp}/real", "&&",
               "identify", "{tmp}/real/k168Nm_v4300.csv", "--write-rig", "{tmp}/real/rig.json", "&&",
               "design", "--rig", "{tmp}/real/rig.json", "--out", "{tmp}/design_real", "--quiet")

# --- numbers derived from several fields of one command's JSON ---------------------------------------------------
PAPER_OMEGA = {"1.6": 0.9484, "0.4": 0.9308}  # the paper's Fig. 9 frequencies (printed values, section 5)
PAPER_A1_MM = 24.671  # the paper's printed A1 (section 2)


def _moduli(mults):
    return [abs(complex(re, im)) for re, im in mults]


def modulus(i, key="multipliers"):
    """|multiplier| i, in the order the command prints them."""
    def get(d):
        return _moduli(d[key])[i]
    get.__name__ = f"|{key}[{i}]|"
    return get


def _named_right(clean):
    def count(scores):
        return sum(r["outcome"] == "right" and (r["label"] == "none") == clean for r in scores["rows"])

    count.__name__ = "clean recordings called none" if clean else "effects named right"
    return count


def _augmented_vs_baseline(outcome, closer):
    """How many verdicts of this outcome (right, false_alarm) over the tune halves' two score files have the
    named effect's simulation closer (or farther) to the recording than the baseline's; with closer None,
    how many have both distances."""
    def count(_):
        n = 0
        for f in ("catalogue/tune-scores.json", "catalogue/tune2-scores.json"):
            for r in read_json(f)["rows"]:
                if r["outcome"] != outcome or r["label"] == "none" or "augmented_distance" not in r:
                    continue
                if closer is None or (r["augmented_distance"] < r["baseline_distance"]) == closer:
                    n += 1
        return n

    count.__name__ = f"{outcome} names with the augmented simulation {'closer' if closer else 'farther'}"
    return count


def _augmented_ratio_max(_):
    """The largest augmented / baseline distance among the tune halves' right names."""
    return max(r["augmented_distance"] / r["baseline_distance"]
               for f in ("catalogue/tune-scores.json", "catalogue/tune2-scores.json") for r in read_json(f)["rows"]
               if r["outcome"] == "right" and r["label"] != "none" and "augmented_distance" in r
               and r["baseline_distance"] > 0)


def _fa_ratios(scores):
    """augmented / baseline distance of each false alarm of a held-out half that has both, as text."""
    vals = [r["augmented_distance"] / r["baseline_distance"] for r in scores["rows"]
            if r["outcome"] == "false_alarm" and "augmented_distance" in r and r.get("baseline_distance", 0) > 0]
    return " and ".join(f"{v:.1f}" for v in sorted(vals)) or "none with both"


def _visibility(row, key, scale):
    def get(scores):
        return scores["impact_visibility"][row][key] * scale

    get.__name__ = f"impact_visibility[{row}].{key}"
    return get


def _flight_gain(cls, key, scale):
    def get(table):
        return table["summary"][cls][key] * scale

    get.__name__ = f"summary[{cls}].{key}"
    return get


def _bench_method(key, field):
    def get(rep):
        return next(m for m in rep["cases"]["methods"] if m["key"] == key)[field]

    get.__name__ = f"cases.methods[{key}].{field}"
    return get


def _diagnose_target_met(rep):
    return "met" if rep["slowest_s"] < rep["target_s"] else "not met"


def _bench_solves_per_s(kind):
    def get(rep):
        a = rep["analytic"]
        return a["n"] / a["t_cont" if kind == "cont" else "t_solve"]

    get.__name__ = f"analytic n / t_{kind}"
    return get


def _bench_lane_speedup(width):
    def get(rep):
        ns = rep["lanes"]["ns"]
        return ns["scalar"] / ns[str(width)]

    get.__name__ = f"lanes scalar / width {width}"
    return get


def largest_modulus(d):
    return max(_moduli(d["multipliers"]))


def first_orbit_largest_modulus(d):
    """`orbit --continue`: the largest |multiplier| of the first row."""
    return max(_moduli(d["orbits"][0]["multipliers"]))


def multipliers_text(mults):
    """'2.930, 1.000, 0.153' / '0.500, 0.995 +- 0.101i': complex pairs written once."""
    out, skip = [], False
    for k, (re_, im) in enumerate(mults):
        if skip:
            skip = False
            continue
        if abs(im) > 1e-12 and k + 1 < len(mults) and abs(mults[k + 1][1] + im) < 1e-9:
            out.append(f"{re_:.3f} +- {abs(im):.3f}i")
            skip = True
        else:
            out.append(f"{re_:.3f}")
    return ", ".join(out)


def special(kind, n=0):
    """The n-th special point of that kind on a `continue` branch."""
    def get(d):
        return [s for s in d["special_points"] if s["kind"] == kind][n]
    return get


def special_p(kind, n=0):
    def get(d):
        return special(kind, n)(d)["p"]
    get.__name__ = f"special_points[{kind}#{n}].p"
    return get


def special_at(i, what):
    def get(d):
        s = d["special_points"][i]
        return s["kind"] if what == "kind" else s["p"] if what == "p" else multipliers_text(s["multipliers"])
    get.__name__ = f"special_points[{i}].{what}"
    return get


def special_ratio(kind):
    """A_c/A_u at an analytic branch's special point: its a over eq. (11)'s A1 = sqrt(-4 alpha / (3 gamma))."""
    def get(d):
        a1 = (-4 * d["params"]["alpha"] / (3 * d["params"]["gamma"])) ** 0.5
        return special(kind)(d)["a"] / a1
    get.__name__ = f"special_points[{kind}].a / A1"
    return get


def folds_text(d):
    return ", ".join(f"{s['p']:.7f}" for s in d["special_points"] if s["kind"] == "fold")


def stable_point(what):
    """The most stable point (smallest largest |multiplier|) on the stable part of a `continue` branch."""
    def get(d):
        pt = min((q for q in d["points"] if q["stable"]), key=lambda q: q["max_abs_multiplier"])
        return pt[what]
    get.__name__ = f"most stable point.{what}"
    return get


def upper_root(what):
    """`solve`: the upper-branch root with the walls in order (v1 < 0 < v2), valid or not."""
    def get(d):
        return next(r for r in d["roots"] if r["branch"] == "upper" and r["v1"] < 0 < r["v2"])[what]
    get.__name__ = f"upper root.{what}"
    return get


def asymmetry(d):
    """tau1 - pi/Omega: how far the left-wall impact is from half a period."""
    return d["tau1"] - 3.141592653589793 / d["Omega"]


def below_paper(d0):
    def get(d):
        return (1 - d["Omega"] / PAPER_OMEGA[d0]) * 100
    get.__name__ = f"% below the paper's Omega at d0 = {d0}"
    return get


def lost_between(which):
    """`orbit --continue`: the last d0 with an orbit before the branch is lost, and the next d0."""
    def get(d):
        rows = d["orbits"]
        k = next(i for i, o in enumerate(rows) if i and not o["converged"] and rows[i - 1]["converged"])
        return rows[k - 1 + which]["d0"]
    get.__name__ = f"branch lost: d0[{which}]"
    return get


def identify_hz(key):
    def get(d):
        return d[key] / (2 * 3.141592653589793)
    get.__name__ = f"{key} / 2 pi"
    return get


def percent_less(key):
    def get(d):
        return (1 - d["model_vs_recording"][key]) * 100
    get.__name__ = f"(1 - model_vs_recording.{key}) * 100"
    return get


def csv_cell(name, match, column):
    """One cell of a CSV the command wrote (reproduce): the first row whose columns equal `match`."""
    def get(d):
        return next(r for r in d["files"][name] if all(str(r[k]) == str(v) for k, v in match.items()))[column]
    get.__name__ = f"{name}[{match}].{column}"
    return get


def _bif(d, rm, start=None):
    return [r for r in d["files"]["bifurcation_chi_0.8"] if float(r["rm"]) == rm and (start is None or r["start"] == start)]


def bif_range(rm, cls, start=None, end=0):
    """lambda_max at its smallest (end 0) or largest (end 1) over the d0 where the motion is `cls`."""
    def get(d):
        v = [float(r["lambda_max"]) for r in _bif(d, rm, start) if r["class"] == cls]
        return (min(v), max(v))[end]
    get.__name__ = f"bifurcation rm {rm} {cls} lambda {'max' if end else 'min'}"
    return get


def bif_periodic_d0(rm, start=None):
    """The d0 where the motion is periodic from `start` (from every start when None), as a list."""
    def get(d):
        rows = _bif(d, rm, start)
        d0s = sorted({float(r["d0"]) for r in rows})
        ok = [x for x in d0s if all(r["class"] == "periodic" for r in rows if float(r["d0"]) == x)]
        return ", ".join(f"{x:g}" for x in ok)
    get.__name__ = f"bifurcation rm {rm} periodic d0 from {start or 'both starts'}"
    return get


def bif_value(rm, d0, start):
    def get(d):
        return next(float(r["lambda_max"]) for r in _bif(d, rm, start) if float(r["d0"]) == d0)
    get.__name__ = f"bifurcation rm {rm} d0 {d0} {start} lambda"
    return get


def bif_all_class(rm, start):
    def get(d):
        classes = {r["class"] for r in _bif(d, rm, start)}
        return "every" if classes == {"chaotic"} else "not every"
    get.__name__ = f"bifurcation rm {rm} from {start}: chaotic at every d0?"
    return get


def eq11_percent(d):
    return abs(d["Ac_over_Au"] - 1) * 100


def gamma_for_print(d):
    """The gamma that gives the paper's printed A1 from eq. (11), A1^2 = -4 alpha / (3 gamma)."""
    return -4 * d["params"]["alpha"] / (3 * (PAPER_A1_MM / 10) ** 2)  # x0 = 10 mm


def print_gap(d):
    return (PAPER_A1_MM / d["si"]["A1_mm"] - 1) * 100



# the stick-slip run diagnosed end to end, and the shipped damper example (data/examples/, tests/make_examples.py),
# whose figure the README shows (written into docs/ by this run)
DIAG_V42 = ("cli", "convert", "colas2019", "data/stickslip/k168Nm_v42.mat", "--out", "{tmp}/v42", "&&",
            "diagnose", "{tmp}/v42/k168Nm_v42.csv")
DIAG_DRAG = ("cli", "diagnose", "data/examples/damper_guide_drag.csv", "--plots", "docs/diagnose_damper_guide_drag")


def candidate_param(effect, key):
    return lambda d: next(c for c in d["candidates"] if c["effect"] == effect)["params"][key]


def v42_belt_over_name(d):
    return 100 * (candidate_param("stick_slip", "belt_speed_m_per_s")(d) / 42e-6 - 1)


def check_value(group, key, scale=1.0):
    return lambda d: d["simulation_check"][group][key] * scale


LIMIT_CYCLE = ("cli", "limit-cycle")
SOLVE_16 = ("cli", "solve", "--d0", "1.6", "--rm", "0.08", "--chi", "0.8")
SOLVE_04 = ("cli", "solve", "--d0", "0.4", "--rm", "0.15", "--chi", "0.8")
SOLVE_3 = ("cli", "solve", "--d0", "3", "--rm", "0.08", "--chi", "0.8")
SIM_UNCONTROLLED = ("cli", "simulate", "--d0", "1", "--rm", "0", "--chi", "0.8")
SIM_04 = ("cli", "simulate", "--d0", "0.4", "--rm", "0.15", "--chi", "0.8")
SIM_3 = ("cli", "simulate", "--d0", "3", "--rm", "0.08", "--chi", "0.8")
ORBIT_16 = ("cli", "orbit", "--d0", "1.6", "--rm", "0.08", "--chi", "0.8")
ORBIT = {d0: ("cli", "orbit", "--d0", d0, "--rm", "0.08", "--chi", "0.8") for d0 in ("0.6", "1.0", "2.0")}
ORBIT_16_NATURAL = ORBIT_16 + ("--continue", "0.5:2.4:0.1")
ORBIT_04_SIM = ("cli", "orbit", "--d0", "0.4", "--rm", "0.15", "--chi", "0.8", "--guess", "simulate")
ORBIT_04_RANDOM = ORBIT_04_SIM + ("--start", "0.6744,-1.133,0.3071,0")
ORBIT_08_SIM = ("cli", "orbit", "--d0", "0.8", "--rm", "0.12", "--chi", "0.8", "--guess", "simulate")
CONT_16 = ("cli", "continue", "--d0", "1.6", "--rm", "0.08", "--chi", "0.8", "--to", "2.4")
CONT_CHI = ("cli", "continue", "--d0", "1.6", "--rm", "0.08", "--chi", "0.8", "--param", "chi", "--to", "0.5",
            "--max-steps", "60")
CONT_RM = ("cli", "continue", "--what", "analytic", "--d0", "1.6", "--rm", "0.08", "--chi", "0.8", "--param", "rm",
           "--to", "0.2")
CONT_RRRLLL = {to: ("cli", "continue", "--d0", "0.4", "--rm", "0.15", "--chi", "0.8", "--pattern", "RRRLLL", "--guess",
                    "1.876126,1.328438,0.293482", "--to", to) for to in ("0.1", "0.8")}
CONT_ANALYTIC_DOWN = ("cli", "continue", "--what", "analytic", "--d0", "1.6", "--rm", "0.08", "--chi", "0.8", "--to",
                      "0.2")
CONT_ANALYTIC = ("cli", "continue", "--what", "analytic", "--d0", "2.0", "--rm", "0.08", "--chi", "0.8", "--to", "2.4")
DP5_CASES = {"16": ("1.6", "0.08", "0.8"), "10": ("1.0", "0.1", "0.7"), "20": ("2.0", "0.1", "0.5"),
             "04": ("0.4", "0.15", "0.8")}
DP5 = {tag: ("cli", "simulate", "--d0", d0, "--rm", rm, "--chi", chi, "--integrator", "dp5", "--periods", "200")
       for tag, (d0, rm, chi) in DP5_CASES.items()}
DP5["04r"] = DP5["04"] + ("--start", "0.6744,-1.133,0.3071,0")
DP5["10_400"] = DP5["10"][:-2]  # the default 400 periods: the window moved, the integrator kept
DP5["10_5000"] = DP5["10"] + ("--lyapunov-periods", "5000")
SIM_RIG = ("cli", "convert", "colas2019", "data/stickslip/k168Nm_v4300.mat", "--out", "{tmp}/u168", "&&",
           "identify", "{tmp}/u168/k168Nm_v4300.csv", "--write-rig", "{tmp}/u168/rig.json", "&&",
           "simulate", "--rig", "{tmp}/u168/rig.json")
LIMIT_CYCLE_RIG = SIM_RIG[:-3] + ("limit-cycle", "--rig", "{tmp}/u168/rig.json")

REGISTRY = {
    "machine": Entry(("machine",), ("text",)),
    "tests_passed": Entry(("pytest",), ("passed",), "{:d}"),
    "tests_xfailed": Entry(("pytest",), ("xfailed",), "{:d}"),
    "tests_minutes": Entry(("pytest",), ("wall_s",), "{:.1f}"),
    "sweep_grid_s": Entry(SWEEP_GRID, ("wall_s",), "{:.1f}"),
    "sweep_grid_ok": Entry(SWEEP_GRID, ("statuses", "ok"), "{:d}"),
    "sweep_grid_cases": Entry(SWEEP_GRID, ("cases",), "{:d}"),
    "many_impacts_sim_ipc": Entry(MANY_IMPACTS_SIM, ("impacts_per_cycle",), "{:.2f}"),
    "many_impacts_sweep_ipc": Entry(MANY_IMPACTS_SWEEP, ("csv", "impacts_per_cycle"), "{:.2f}"),
    "reproduce_quick_s": Entry(REPRODUCE_QUICK, ("wall_s",), "{:.0f}"),
    "reproduce_full_s": Entry(REPRODUCE_FULL, ("wall_s",), "{:.0f}"),
    "sim16_lyap": Entry(SIM_16, ("motion", "lyapunov"), "{:+.4f}"),
    "sim16_lo": Entry(SIM_16, ("motion", "ci", 0), "{:+.4f}"),
    "sim16_hi": Entry(SIM_16, ("motion", "ci", 1), "{:+.4f}"),
    "sim_2_01_05_lyap": Entry(SIM_2_01_05, ("motion", "lyapunov"), "{:+.4f}"),
    "sim_1_01_07_lyap": Entry(SIM_1_01_07, ("motion", "lyapunov"), "{:+.4f}"),
    "starts04_rest_lyap": Entry(STARTS_04, ("attractors", 1, "lyapunov"), "{:+.4f}"),
    "starts04_random_lyap": Entry(STARTS_04, ("attractors", 2, "lyapunov"), "{:+.4f}"),
    "mass_168": Entry(IDENTIFY_168, ("effective_mass", "ratio_to_sheet"), "{:.2f}"),
    "mass_1002": Entry(IDENTIFY_1002, ("effective_mass", "ratio_to_sheet"), "{:.2f}"),
    **{f"{half}_{tag}_{what}": Entry(("file", f"catalogue/{half}-scores.json"), ("summary", level, key), fmt)
       for half in ("holdout", "tune", "tune2")
       for tag, level in (("01", "0.1 %"), ("03", "0.3 %"), ("1", "1 %"), ("all", "all"))
       for what, key, fmt in (("n", "n", "{:d}"), ("right", "right", "{:d}"), ("fa", "false_alarms", "{:d}"),
                              ("miss", "misses", "{:d}"), ("failed", "failed", "{:d}"))},
    # each miss against the detection limit stated for the true effect (tests/blind_limits.py)
    **{f"{half}_{tag}_miss_{what}": Entry(("file", f"catalogue/{half}-scores.json"), ("summary", level, key), "{:d}")
       for half in ("holdout",)
       for tag, level in (("01", "0.1 %"), ("03", "0.3 %"), ("1", "1 %"), ("all", "all"))
       for what, key in (("above", "misses_limit_above_truth"), ("below", "misses_limit_below_truth"),
                         ("undet", "misses_limit_not_determinable"), ("nocomp", "misses_no_comparable_limit"))},
    # a second fresh half scored once with the held-out half's methods (a replicate: docs/heldout-4788-scores.json)
    **{f"rep4788_{tag}_{what}": Entry(("file", "docs/heldout-4788-scores.json"), ("summary", level, key), "{:d}")
       for tag, level in (("01", "0.1 %"), ("03", "0.3 %"), ("1", "1 %"), ("all", "all"))
       for what, key in (("n", "n"), ("right", "right"), ("fa", "false_alarms"))},
    # a second fresh half scored once with the held-out half's methods (a replicate: docs/heldout-5166-scores.json)
    **{f"rep5166_{tag}_{what}": Entry(("file", "docs/heldout-5166-scores.json"), ("summary", level, key), "{:d}")
       for tag, level in (("01", "0.1 %"), ("03", "0.3 %"), ("1", "1 %"), ("all", "all"))
       for what, key in (("n", "n"), ("right", "right"), ("fa", "false_alarms"))},
    # the held-out half 4663-4787, scored once with 00efb34: its report (docs/heldout-4662-report.md)
    **{f"prev4662_all_{what}": Entry(("report", "docs/heldout-4662-report.md"), ("summary", "all", key), "{:d}")
       for what, key in (("right", "right"), ("fa", "false_alarms"))},
    # the held-out halves scored before the last one (kept in the repository: docs/heldout-<first>-scores.json)
    **{f"prev{first}_{tag}_{what}": Entry(("file", f"docs/heldout-{first}-scores.json"), ("summary", level, key), "{:d}")
       for first in (2394, 2520, 2646, 2772, 2898, 3024, 3150, 3276, 3402, 3528, 3654, 3780, 3906, 4032, 4158, 4284, 4410, 4536, 4914, 5040, 5292, 5418, 5544, 5670, 5796, 5922, 6048, 6174, 6300, 6426, 6552, 6678) for tag, level in (("all", "all"),)
       for what, key in (("right", "right"), ("fa", "false_alarms"))},
    **{f"{half}_{what}": Entry(("file", f"catalogue/{half}-scores.json"), _named_right(what == "clean_right"), "{:d}")
       for half in ("holdout", "tune", "tune2") for what in ("clean_right", "effects_right")},
    # what free-flight laws gain on the held-out half's clean recordings whose impacts are mostly seen
    # (tests/blind_flight_gains.py on the diagnose outputs `make catalogue` keeps)
    "holdout_flight_clean_n": Entry(("file", "catalogue/holdout-flight-gains.json"), _flight_gain("clean", "recordings", 1), "{:d}"),
    "holdout_flight_clean_gain": Entry(("file", "catalogue/holdout-flight-gains.json"),
                                       _flight_gain("clean", "largest_min_gain", 100), "{:.1f}"),
    # how many of the model's impacts each noise level lets any detector see (tests/blind_evaluate.visibility_table)
    **{f"holdout_vis_{tag}_{field}": Entry(("file", "catalogue/holdout-scores.json"),
                                           _visibility(f"{level} displacement", key, scale), fmt)
       for tag, level in (("01", "0.1 %"), ("03", "0.3 %"), ("1", "1 %"))
       for field, key, scale, fmt in (("pct", "visible_fraction", 100, "{:.0f}"), ("z", "median_z", 1, "{:.2g}"))
       if field == "pct" or tag == "1"},
    **{f"bench_{key}_{field}": Entry(BENCH, _bench_method(key, field), fmt)
       for key in ("ours", "dp5eq", "c", "nbl", "lsoda", "ivp")
       for field, fmt in (("ms", "{:.2f}"), ("ratio", "{:.2f}"), ("rtol", "{:g}"))
       if not (key == "ours" and field == "ratio")},  # ours is the unit
    "bench_grid_s": Entry(BENCH, ("grid", "t"), "{:.2f}"),
    "bench_analytic_cont": Entry(BENCH, _bench_solves_per_s("cont"), "{:,.0f}"),
    "bench_analytic_solve": Entry(BENCH, _bench_solves_per_s("solve"), "{:,.0f}"),
    "bench_solve_warm_s": Entry(BENCH, ("startup", "cmds", "solve", 1), "{:.2f}"),
    "bench_solve_cold_s": Entry(BENCH, ("startup", "cmds", "solve", 0), "{:.1f}"),
    "bench_numba_import_s": Entry(BENCH, ("startup", "numba_import"), "{:.2f}"),
    **{f"bench_lane_{w}": Entry(BENCH, _bench_lane_speedup(w), "{:.1f}") for w in (4, 8, 16)},
    "bench_diagnose_damper_s": Entry(("file", "benchmarks/RESULTS_diagnose.json"), ("rows", 0, "wall_min_s"), "{:.1f}"),
    "bench_diagnose_free_s": Entry(("file", "benchmarks/RESULTS_diagnose.json"), ("rows", 1, "wall_min_s"), "{:.1f}"),
    # blind seed 44 simulated 24 s: a near miss, its candidate refitted on the null model's replicates
    "bench_diagnose_near_miss_s": Entry(("file", "benchmarks/RESULTS_diagnose.json"), ("rows", 2, "wall_min_s"), "{:.1f}"),
    "bench_diagnose_target": Entry(("file", "benchmarks/RESULTS_diagnose.json"), _diagnose_target_met),
    "design_paper_sims": Entry(DESIGN_PAPER, ("simulations",), "{:d}"),
    "design_paper_s": Entry(DESIGN_PAPER, ("wall_s",), "{:.0f}"),
    "design_rec_material": Entry(DESIGN_PAPER, ("recommended", "material")),
    "design_rec_rm": Entry(DESIGN_PAPER, ("recommended", "rm"), "{:.4g}"),
    "design_rec_d0": Entry(DESIGN_PAPER, ("recommended", "d0"), "{:.4g}"),
    "design_rec_mass_g": Entry(DESIGN_PAPER, ("recommended", "secondary_mass_kg"), "{:.1f}"),
    "design_rec_clearance_mm": Entry(DESIGN_PAPER, ("recommended", "clearance_mm"), "{:.1f}"),
    "design_rec_q": Entry(DESIGN_PAPER, ("recommended", "amplitude_quantile_over_Au"), "{:.3f}"),
    "design_rec_ci_lo": Entry(DESIGN_PAPER, ("recommended", "ci95", 0), "{:.3f}"),
    "design_rec_ci_hi": Entry(DESIGN_PAPER, ("recommended", "ci95", 1), "{:.3f}"),
    "design_rec_rest": Entry(DESIGN_PAPER, ("recommended", "why", "quantile_by_start", "rest"), "{:.3f}"),
    "design_rec_lc": Entry(DESIGN_PAPER, ("recommended", "why", "quantile_by_start", "limit-cycle"), "{:.3f}"),
    "design_paper_rm": Entry(DESIGN_PAPER, ("paper_pick", "steel-steel", "rm"), "{:.4g}"),
    "design_paper_d0": Entry(DESIGN_PAPER, ("paper_pick", "steel-steel", "d0"), "{:.4g}"),
    "design_paper_analytic": Entry(DESIGN_PAPER, ("paper_pick", "steel-steel", "analytic_Ac_over_Au"), "{:.3f}"),
    "design_paper_q": Entry(DESIGN_PAPER, ("paper_pick", "steel-steel", "verified", "amplitude_quantile_over_Au"),
                            "{:.3f}"),
    "design_paper_lc": Entry(DESIGN_PAPER, ("paper_pick", "steel-steel", "verified", "why", "quantile_by_start",
                                            "limit-cycle"), "{:.3f}"),
    "design_paper_ratio": Entry(DESIGN_PAPER, ("paper_pick", "steel-steel", "quantile_ratio"), "{:.1f}"),
    "design_real_q": Entry(DESIGN_REAL, ("recommended", "amplitude_quantile_over_Au"), "{:.3f}"),
    "design_real_rm": Entry(DESIGN_REAL, ("recommended", "rm"), "{:.4g}"),
    "design_real_d0": Entry(DESIGN_REAL, ("recommended", "d0"), "{:.4g}"),
    "design_real_clearance_mm": Entry(DESIGN_REAL, ("recommended", "clearance_mm"), "{:.2f}"),
    "design_real_Au_mm": Entry(DESIGN_REAL, ("A_u_mm",), "{:.4f}"),
    # the named effect's simulation against the baseline's on the tune halves' right names
    # the blind friction_higher_order recordings visible against the best refitted cubic (tests/blind_friction_premise.py)
    "friction_premise_n": Entry(("file", "docs/blind_friction_premise.json"), ("n",), "{:d}"),
    "friction_premise_visible": Entry(("file", "docs/blind_friction_premise.json"), ("visible_against_best_cubic",), "{:d}"),
    "tune_aug_right_n": Entry(("file", "catalogue/tune-scores.json"), _augmented_vs_baseline("right", None), "{:d}"),
    "tune_aug_right_closer": Entry(("file", "catalogue/tune-scores.json"), _augmented_vs_baseline("right", True), "{:d}"),
    "tune_aug_right_farther": Entry(("file", "catalogue/tune-scores.json"), _augmented_vs_baseline("right", False),
                                    "{:d}"),
    "tune_aug_right_ratio_max": Entry(("file", "catalogue/tune-scores.json"), _augmented_ratio_max, "{:.1f}"),
    "prev3654_fa_ratios": Entry(("file", "docs/heldout-3654-scores.json"), _fa_ratios, "{}"),
    # diagnose end to end: the stick-slip run, and the damper example's simulation check
    "v42_belt": Entry(DIAG_V42, candidate_param("stick_slip", "belt_speed_m_per_s"), "{:.4g}"),
    "v42_belt_se": Entry(DIAG_V42, lambda d: next(c for c in d["candidates"] if c["effect"] == "stick_slip")
                         ["errors"]["belt_speed_m_per_s"], "{:.2g}"),
    "v42_stick_fraction": Entry(DIAG_V42, candidate_param("stick_slip", "stick_fraction"), "{:.4g}"),
    "v42_stick_phases": Entry(DIAG_V42, candidate_param("stick_slip", "stick_phases"), "{:.0f}"),
    "v42_belt_over_name_pct": Entry(DIAG_V42, v42_belt_over_name, "{:.0f}"),
    "v42_verdict": Entry(DIAG_V42, ("verdict", "effect"), "{}"),
    "v42_wall_s": Entry(DIAG_V42, ("wall_s",), "{:.1f}"),
    "drag_verdict": Entry(DIAG_DRAG, ("verdict", "effect"), "{}"),
    "drag_base_cyc_mm": Entry(DIAG_DRAG, check_value("baseline", "cycle_amplitude_m", 1e3), "{:.3g}"),
    "drag_aug_cyc_mm": Entry(DIAG_DRAG, check_value("augmented", "cycle_amplitude_m", 1e3), "{:.3g}"),
    "drag_rec_cyc_mm": Entry(DIAG_DRAG, check_value("recording", "cycle_amplitude_m", 1e3), "{:.3g}"),
    "drag_base_dist": Entry(DIAG_DRAG, check_value("baseline", "distance_to_recording"), "{:.2f}"),
    "drag_aug_dist": Entry(DIAG_DRAG, check_value("augmented", "distance_to_recording"), "{:.2f}"),
    # Units: from a recording to a simulation of it (k168Nm_v4300)
    "u168_meas_amp_mm": Entry(IDENTIFY_168, ("model_vs_recording", "measured", "amplitude_m"), "{:.4f}"),
    "u168_meas_hz": Entry(IDENTIFY_168, ("model_vs_recording", "measured", "frequency_Hz"), "{:.4f}"),
    "u168_sim_amp_mm": Entry(IDENTIFY_168, ("model_vs_recording", "simulated", "amplitude_m"), "{:.4f}"),
    "u168_sim_hz": Entry(IDENTIFY_168, ("model_vs_recording", "simulated", "frequency_Hz"), "{:.4f}"),
    "u168_x0_mm": Entry(IDENTIFY_168, ("x0_m",), "{:.3f}"),
    "u168_mass_kg": Entry(IDENTIFY_168, ("effective_mass_kg",), "{:.4f}"),
    "u168_omega_hz": Entry(IDENTIFY_168, identify_hz("omega_rad_per_s"), "{:.2f}"),
    "u168_sheet_hz": Entry(IDENTIFY_168, identify_hz("omega_rig_rad_per_s"), "{:.2f}"),
    "u168_omega_hz1": Entry(IDENTIFY_168, identify_hz("omega_rad_per_s"), "{:.1f}"),
    "u168_sheet_hz1": Entry(IDENTIFY_168, identify_hz("omega_rig_rad_per_s"), "{:.1f}"),
    "u168_fit_error": Entry(IDENTIFY_168, ("methods", "weak_form", "fit_error"), "{:.2f}"),
    "u168_amp_less_pct": Entry(IDENTIFY_168, percent_less("amplitude_ratio"), "{:.0f}"),
    "u168_freq_less_pct": Entry(IDENTIFY_168, percent_less("frequency_ratio"), "{:.0f}"),
    "u168_simrig_amp_mm": Entry(SIM_RIG, ("si", "amplitude_mm"), "{:.4f}"),
    "u168_simrig_hz": Entry(SIM_RIG, ("si", "frequency_Hz"), "{:.2f}"),
    "u168_velocity": Entry(LIMIT_CYCLE_RIG, ("si", "velocity_amplitude_m_per_s"), "{:.4f}"),
    # What differs from the print: eq. (11) with the rounded eq. (12) values
    "a1_nondim": Entry(LIMIT_CYCLE, ("A1",), "{:.5f}"),
    "a1_mm": Entry(LIMIT_CYCLE, ("si", "A1_mm"), "{:.3f}"),
    "a1_pp_mm": Entry(LIMIT_CYCLE, ("si", "peak_to_peak_mm"), "{:.3f}"),
    "a1_print_gamma": Entry(LIMIT_CYCLE, gamma_for_print, "{:.6f}"),
    "a1_print_gap_pct": Entry(LIMIT_CYCLE, print_gap, "{:.2f}"),
    "mean_shift_mm": Entry(LIMIT_CYCLE, ("si", "mean_shift_mm"), "{:.3f}"),
    # The analytical solution
    "solve16_Omega": Entry(SOLVE_16, ("Omega",), "{:.5f}"),
    "solve16_ratio": Entry(SOLVE_16, ("Ac_over_Au",), "{:.3f}"),
    "solve16_asym": Entry(SOLVE_16, asymmetry, "{:.3f}"),
    "solve04_upper_a": Entry(SOLVE_04, upper_root("a"), "{:.4f}"),
    "solve04_upper_ratio": Entry(SOLVE_04, upper_root("Ac_over_Au"), "{:.3f}"),
    "solve04_upper_Omega": Entry(SOLVE_04, upper_root("Omega"), "{:.4f}"),
    "solve04_a": Entry(SOLVE_04, ("a",), "{:.4f}"),
    "solve04_ratio": Entry(SOLVE_04, ("Ac_over_Au",), "{:.3f}"),
    "solve04_branch": Entry(SOLVE_04, ("branch",)),
    "solve3_ratio": Entry(SOLVE_3, ("Ac_over_Au",), "{:.3f}"),
    "solve3_Omega": Entry(SOLVE_3, ("Omega",), "{:.4f}"),
    "sim3_ratio": Entry(SIM_3, ("Ac_over_Au",), "{:.3f}"),
    "sim3_ipc": Entry(SIM_3, ("impacts_per_cycle",), "{:.2f}"),
    # Simulation
    "unc_pp_mm": Entry(SIM_UNCONTROLLED, ("si", "peak_to_peak_mm"), "{:.2f}"),
    "unc_mean_mm": Entry(SIM_UNCONTROLLED, ("si", "mean_mm"), "{:.3f}"),
    "unc_hz": Entry(SIM_UNCONTROLLED, ("si", "frequency_Hz"), "{:.3f}"),
    "unc_eq11_pct": Entry(SIM_UNCONTROLLED, eq11_percent, "{:.2f}"),
    "sim16_Omega": Entry(SIM_16, ("Omega",), "{:.4f}"),
    "sim16_ratio": Entry(SIM_16, ("Ac_over_Au",), "{:.3f}"),
    "sim16_pattern": Entry(SIM_16, ("pattern",)),
    "sim16_ipc": Entry(SIM_16, ("impacts_per_cycle",), "{:.1f}"),
    "sim16_below_pct": Entry(SIM_16, below_paper("1.6"), "{:.1f}"),
    "sim04_Omega": Entry(SIM_04, ("Omega",), "{:.4f}"),
    "sim04_ratio": Entry(SIM_04, ("Ac_over_Au",), "{:.3f}"),
    "sim04_class": Entry(SIM_04, ("motion", "class")),
    "sim04_period": Entry(SIM_04, ("motion", "period_impacts"), "{:d}"),
    "sim04_pattern": Entry(SIM_04, ("motion", "pattern")),
    "sim04_lyap": Entry(SIM_04, ("motion", "lyapunov"), "{:+.4f}"),
    "sim04_lo": Entry(SIM_04, ("motion", "ci", 0), "{:+.4f}"),
    "sim04_hi": Entry(SIM_04, ("motion", "ci", 1), "{:+.4f}"),
    "sim04_below_pct": Entry(SIM_04, below_paper("0.4"), "{:.1f}"),
    # Exact orbits and stability
    "orb16_Omega": Entry(ORBIT_16, ("Omega",), "{:.6f}"),
    "orb16_ratio": Entry(ORBIT_16, ("Ac_over_Au",), "{:.3f}"),
    "orb16_m0": Entry(ORBIT_16, modulus(0), "{:.2f}"),
    "orb16_m1": Entry(ORBIT_16, modulus(1), "{:.3f}"),
    "orb16_m2": Entry(ORBIT_16, modulus(2), "{:.3f}"),
    "orb06_max": Entry(ORBIT["0.6"], largest_modulus, "{:.1f}"),
    "orb10_max": Entry(ORBIT["1.0"], largest_modulus, "{:.1f}"),
    "orb20_max": Entry(ORBIT["2.0"], largest_modulus, "{:.2f}"),
    "orbnat_Omega": Entry(ORBIT_16_NATURAL, ("orbits", 0, "Omega"), "{:.4f}"),
    "orbnat_max": Entry(ORBIT_16_NATURAL, first_orbit_largest_modulus, "{:.1f}"),
    "orbnat_lost_lo": Entry(ORBIT_16_NATURAL, lost_between(0), "{:g}"),
    "orbnat_lost_hi": Entry(ORBIT_16_NATURAL, lost_between(1), "{:g}"),
    **{f"cont16_sp{i}_{w}": Entry(CONT_16, special_at(i, w), "{:.7f}" if w == "p" else "{}")
       for i in range(5) for w in ("kind", "p", "mults")},
    "cont16_fold_hi": Entry(CONT_16, special_p("fold", 2), "{:.4f}"),
    "cont16_pd": Entry(CONT_16, special_p("period doubling"), "{:.4f}"),
    "cont16_stable_d0": Entry(CONT_16, stable_point("p"), "{:.4f}"),
    "cont16_stable_Omega": Entry(CONT_16, stable_point("Omega"), "{:.4f}"),
    "cont16_stable_max": Entry(CONT_16, stable_point("max_abs_multiplier"), "{:.3f}"),
    "contchi_ns": Entry(CONT_CHI, special_p("Neimark-Sacker"), "{:.7f}"),
    "contchi_pd": Entry(CONT_CHI, special_p("period doubling"), "{:.7f}"),
    "contrm_folds": Entry(CONT_RM, folds_text),
    "r3_pd": Entry(CONT_RRRLLL["0.1"], special_p("period doubling"), "{:.7f}"),
    "r3_graze": Entry(CONT_RRRLLL["0.1"], special_p("grazing"), "{:.7f}"),
    "r3_fold": Entry(CONT_RRRLLL["0.8"], special_p("fold"), "{:.7f}"),
    "analytic_fold": Entry(CONT_ANALYTIC, special_p("fold"), "{:.7f}"),
    "analytic_fold2": Entry(CONT_ANALYTIC, special_p("fold"), "{:.2f}"),
    "analytic_fold_ratio": Entry(CONT_ANALYTIC, special_ratio("fold"), "{:.3f}"),
    "analytic_low": Entry(CONT_ANALYTIC_DOWN, special_p("boundary"), "{:.2f}"),
    "analytic_low_ratio": Entry(CONT_ANALYTIC_DOWN, special_ratio("boundary"), "{:.3f}"),
    **{f"dp5_{tag}_{w}": Entry(src, ("motion", *path), "{:+.4f}")
       for tag, src in DP5.items() for w, path in (("lyap", ("lyapunov",)), ("lo", ("ci", 0)), ("hi", ("ci", 1)))},
    "dp5_04_class": Entry(DP5["04"], ("motion", "class")),
    "dp5_04r_class": Entry(DP5["04r"], ("motion", "class")),
    "sim_1_01_07_lo": Entry(SIM_1_01_07, ("motion", "ci", 0), "{:+.4f}"),
    "sim_1_01_07_hi": Entry(SIM_1_01_07, ("motion", "ci", 1), "{:+.4f}"),
    "starts04_lc_ratio": Entry(STARTS_04, ("attractors", 0, "Ac_over_Au"), "{:.4f}"),
    "starts04_rest_ratio": Entry(STARTS_04, ("attractors", 1, "Ac_over_Au"), "{:.2f}"),
    "starts04_rest_ipc": Entry(STARTS_04, ("attractors", 1, "impacts_per_cycle"), "{:.2f}"),
    "starts04_random_ratio": Entry(STARTS_04, ("attractors", 2, "Ac_over_Au"), "{:.4f}"),
    "starts04_random_Omega": Entry(STARTS_04, ("attractors", 2, "Omega"), "{:.5f}"),
    "starts04_random_lo": Entry(STARTS_04, ("attractors", 2, "ci", 0), "{:+.4f}"),
    "starts04_random_hi": Entry(STARTS_04, ("attractors", 2, "ci", 1), "{:+.4f}"),
    "orb04r_Omega": Entry(ORBIT_04_RANDOM, ("Omega",), "{:.6f}"),
    "orb04r_m0": Entry(ORBIT_04_RANDOM, modulus(0), "{:.4f}"),
    "orb04r_m1": Entry(ORBIT_04_RANDOM, modulus(1), "{:.4f}"),
    "orb04r_m2": Entry(ORBIT_04_RANDOM, modulus(2), "{:.3f}"),
    "orb04r_dist": Entry(ORBIT_04_RANDOM, ("simulation", "section_distance"), "{:.4f}"),
    "orb04_Omega": Entry(ORBIT_04_SIM, ("Omega",), "{:.6f}"),
    "orb04_ratio": Entry(ORBIT_04_SIM, ("Ac_over_Au",), "{:.3f}"),
    "orb04_m0": Entry(ORBIT_04_SIM, modulus(0), "{:.3f}"),
    "orb04_m1": Entry(ORBIT_04_SIM, modulus(1), "{:.3f}"),
    "orb04_m2": Entry(ORBIT_04_SIM, modulus(2), "{:.3f}"),
    "orb04_dist": Entry(ORBIT_04_SIM, ("simulation", "section_distance"), "{:.1e}"),
    "orb08_Omega": Entry(ORBIT_08_SIM, ("Omega",), "{:.6f}"),
    "orb08_max": Entry(ORBIT_08_SIM, largest_modulus, "{:.3f}"),
    "orb08_dist": Entry(ORBIT_08_SIM, ("simulation", "section_distance"), "{:.1e}"),
    # Reproducing the paper (the full run's CSVs)
    "rep_pp_mm": Entry(REPRODUCE_FULL, csv_cell("table1", {"quantity": "peak-to-peak displacement (mm)"}, "ours"),
                       "{:.2f}"),
    "rep_hz": Entry(REPRODUCE_FULL, csv_cell("table1", {"quantity": "peak frequency (Hz)"}, "ours"), "{:.3f}"),
    "rep_mean_mm": Entry(REPRODUCE_FULL, csv_cell("table1", {"quantity": "shift of mean (mm)"}, "ours"), "{:.3f}"),
    "rep_008_lo": Entry(REPRODUCE_FULL, bif_range(0.08, "chaotic", end=0), "{:+.2f}"),
    "rep_008_hi": Entry(REPRODUCE_FULL, bif_range(0.08, "chaotic", end=1), "{:+.2f}"),
    "rep_008_periodic": Entry(REPRODUCE_FULL, bif_periodic_d0(0.08)),
    "rep_16_lc": Entry(REPRODUCE_FULL, bif_value(0.08, 1.6, "limit-cycle"), "{:+.3f}"),
    "rep_16_rest": Entry(REPRODUCE_FULL, bif_value(0.08, 1.6, "rest"), "{:+.3f}"),
    "rep_015_periodic_lc": Entry(REPRODUCE_FULL, bif_periodic_d0(0.15, "limit-cycle")),
    "rep_015_rest_every": Entry(REPRODUCE_FULL, bif_all_class(0.15, "rest")),
    "rep_015_rest_lo": Entry(REPRODUCE_FULL, bif_range(0.15, "chaotic", "rest", 0), "{:+.2f}"),
    "rep_015_rest_hi": Entry(REPRODUCE_FULL, bif_range(0.15, "chaotic", "rest", 1), "{:+.2f}"),
    # Identifying friction: the report's synthetic recordings
    **{f"idsyn_{fs}_{m}_{c}": Entry(REPRODUCE_FULL, csv_cell("identification_synthetic", {"fs_Hz": fs, "method": m}, c),
                                    "{:.3f}" if c == "fit_error" else "{:.4g}")
       for fs in (256, 2000) for m in ("paper", "weak_form") for c in ("alpha", "beta", "gamma", "fit_error")},
}
SCALE = {"tests_minutes": 1 / 60, "design_rec_mass_g": 1000,  # seconds -> minutes, kg -> g
         **{k: 1000 for k in ("u168_meas_amp_mm", "u168_sim_amp_mm", "u168_x0_mm")}}  # m -> mm


def machine():
    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return {"text": f"{os.cpu_count()} cores (nproc), {model}, load average {load:.1f} at the start of the run"}


def run_cli(argv, tmp):
    """Run one command with --json (or a chain `A ... && B ...`: the earlier ones prepare files, the
    last one's JSON and wall time are returned)."""
    argv = [a.replace("{tmp}", tmp) for a in argv]
    while "&&" in argv:
        k = argv.index("&&")
        pre, argv = argv[:k], argv[k + 1:]
        p = subprocess.run([sys.executable, "-m", "impactdamper", *pre], capture_output=True, text=True)
        if p.returncode != 0:
            raise SystemExit(f"error: impactdamper {' '.join(pre)} failed ({p.returncode}): {p.stderr.strip()[-400:]}")
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "impactdamper", *argv, "--json"], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if p.returncode not in (0, 3, 4):
        raise SystemExit(f"error: impactdamper {' '.join(argv)} failed ({p.returncode}): {p.stderr.strip()[-400:]}")
    data = json.loads(p.stdout)
    data["wall_s"] = wall
    if argv[0] == "reproduce":  # the CSVs behind the report, for numbers read from them
        import csv

        out = Path(argv[argv.index("--out") + 1])
        data["files"] = {f.stem: list(csv.DictReader(f.open(newline=""))) for f in sorted(out.glob("*.csv"))
                         if f.stat().st_size < 2_000_000}
    if argv[0] == "sweep":  # the first row of the CSV, for numbers read from a sweep's rows
        import csv

        out = argv[argv.index("--out") + 1]
        with open(out, newline="") as fh:
            data["csv"] = {k: _number(v) for k, v in next(csv.DictReader(fh)).items()}
    return data


def _number(text):
    try:
        return float(text)
    except ValueError:
        return text


def read_json(path):
    """A JSON file another command wrote (e.g. `make catalogue`'s scores): read, not rerun."""
    p = Path(path)
    if not p.exists():
        raise SystemExit(f"error: {path} is missing: run the command that writes it first (see the README)")
    return json.loads(p.read_text())


def read_report(path):
    """The summary table of a blind_evaluate report (Markdown) kept where its scores JSON was not (the
    held-out half 4663-4787's, whose JSON was lost with its catalogue folder): {"summary": {level: ...}}."""
    p = Path(path)
    if not p.exists():
        raise SystemExit(f"error: {path} is missing")
    keys = {"n": "n", "named right": "right", "false alarms": "false_alarms", "misses": "misses", "failed": "failed"}
    summary, head = {}, None
    for line in p.read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if cells[0] == "noise" and "named right" in cells:
            head = cells
        elif head and line.startswith("|") and not cells[0].startswith("---"):
            summary[cells[0]] = {keys[h]: int(c) for h, c in zip(head, cells) if h in keys}
            if cells[0] == "all":
                return {"summary": summary}
    raise SystemExit(f"error: {path} has no summary table")


def run_pytest():
    """`make test` itself (the README's test command: the Makefile holds pytest's options, in one place)."""
    t0 = time.perf_counter()
    p = subprocess.run(["make", "-s", "test"], capture_output=True, text=True,
                       cwd=Path(__file__).resolve().parent.parent)
    wall = time.perf_counter() - t0
    tail = p.stdout.strip().splitlines()[-1] if p.stdout.strip() else ""
    counts = {k: int(v) for v, k in re.findall(r"(\d+) (passed|failed|xfailed|skipped|errors?)", tail)}
    if p.returncode != 0:
        raise SystemExit(f"error: the test suite failed: {tail}")
    if "passed" not in counts:
        raise SystemExit(f"error: cannot read the test summary line: {tail!r}")
    return {"passed": counts.get("passed", 0), "xfailed": counts.get("xfailed", 0), "wall_s": wall}


def measure(keys, log=print):
    """{key: formatted value} for the keys asked, each source run once."""
    results, out = {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        for key in keys:
            e = REGISTRY[key]
            if e.source not in results:
                log(f"running {' '.join(e.source)}")
                kind = e.source[0]
                results[e.source] = (machine() if kind == "machine" else run_pytest() if kind == "pytest"
                                     else read_json(e.source[1]) if kind == "file"
                                     else read_report(e.source[1]) if kind == "report" else run_cli(e.source[1:], tmp))
            v = results[e.source]
            if callable(e.path):
                v = e.path(v)
            else:
                for k in e.path:
                    v = v[k]
            if key in SCALE:
                v = float(v) * SCALE[key]
            elif isinstance(v, str) and e.fmt != "{}":
                v = float(v)  # a CSV cell
            if e.fmt == "{:d}":
                v = int(v)
            out[key] = e.fmt.format(v)
    return out


def fill(text, values):
    """Replace the value inside every marker whose key is in `values`."""
    return MARKER.sub(lambda m: f"<!--n:{m.group(1)}-->{values[m.group(1)]}<!--/n-->" if m.group(1) in values
                      else m.group(0), text)


def _path_text(path):
    return getattr(path, "__name__", "computed") if callable(path) else ".".join(map(str, path))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("readme", type=Path)
    ap.add_argument("--only", help="comma list of keys (default: every key with a marker in the README)")
    ap.add_argument("--list", action="store_true", help="list registered keys and the markers found")
    args = ap.parse_args(argv)
    text = args.readme.read_text()
    present = [m.group(1) for m in MARKER.finditer(text)]
    unknown = sorted(set(present) - set(REGISTRY))
    if unknown:
        print(f"error: markers without a registry entry: {', '.join(unknown)}", file=sys.stderr)
        return 2
    if args.list:
        for k, e in REGISTRY.items():
            print(f"{k:<24} {'in README' if k in present else 'unused':<10} {' '.join(e.source)} -> {_path_text(e.path)}")
        return 0
    keys = args.only.split(",") if args.only else list(dict.fromkeys(present))
    bad = [k for k in keys if k not in REGISTRY]
    if bad:
        print(f"error: unknown keys: {', '.join(bad)}", file=sys.stderr)
        return 2
    values = measure(keys, log=lambda m: print(m, file=sys.stderr))
    args.readme.write_text(fill(text, values))
    for k in keys:
        print(f"{k} = {values[k]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
