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

MARKER = re.compile(r"<!--n:([A-Za-z0-9_]+)-->(.*?)<!--/n-->", re.S)


@dataclass(frozen=True)
class Entry:
    """source: ('cli', argv...) an impactdamper command with --json; ('pytest',); ('machine',).
    path: keys into the source's JSON (or 'wall_s' for the command's wall time); fmt: str.format."""

    source: tuple
    path: tuple
    fmt: str = "{}"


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
    **{f"holdout_{tag}_{what}": Entry(("file", "catalogue/holdout-scores.json"), ("summary", level, key), fmt)
       for tag, level in (("01", "0.1 %"), ("03", "0.3 %"), ("1", "1 %"), ("all", "all"))
       for what, key, fmt in (("n", "n", "{:d}"), ("right", "right", "{:d}"), ("fa", "false_alarms", "{:d}"),
                              ("miss", "misses", "{:d}"), ("failed", "failed", "{:d}"))},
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
}
SCALE = {"tests_minutes": 1 / 60, "design_rec_mass_g": 1000}  # seconds -> minutes, kg -> g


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


def run_pytest():
    t0 = time.perf_counter()
    # the project's addopts already hold -q; a second -q would drop the summary line read here
    p = subprocess.run([sys.executable, "-m", "pytest", "-p", "no:cacheprovider"], capture_output=True, text=True)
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
                                     else read_json(e.source[1]) if kind == "file" else run_cli(e.source[1:], tmp))
            v = results[e.source]
            for k in e.path:
                v = v[k]
            if key in SCALE:
                v = v * SCALE[key]
            if e.fmt == "{:d}":
                v = int(v)
            out[key] = e.fmt.format(v)
    return out


def fill(text, values):
    """Replace the value inside every marker whose key is in `values`."""
    return MARKER.sub(lambda m: f"<!--n:{m.group(1)}-->{values[m.group(1)]}<!--/n-->" if m.group(1) in values
                      else m.group(0), text)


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
            print(f"{k:<24} {'in README' if k in present else 'unused':<10} {' '.join(e.source)} -> {'.'.join(e.path)}")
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
