"""Benchmark of `impactdamper design` (part of `make bench`): simulations per second inside a design
study and the wall time of a full study of at least 20,000 simulations on this machine.

    python benchmarks/bench_design.py --out benchmarks/RESULTS_design.md [--quick]
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="benchmarks/RESULTS_design.md")
    ap.add_argument("--quick", action="store_true", help="a small study (a check, not the benchmark)")
    a = ap.parse_args(argv)
    # the full study: 2 materials, grid 6 x 10, 2 refinement levels, 120 common samples, 200 fresh ones (> 20,000 runs)
    args = (["--grid", "3x4", "--levels", "1", "--samples", "8", "--verify-samples", "16"] if a.quick else
            ["--grid", "6x10", "--levels", "2", "--samples", "120", "--verify-samples", "200"])
    env = dict(os.environ)
    with tempfile.TemporaryDirectory() as tmp:
        # warm the kernels first (compile excluded from the timing)
        subprocess.run([sys.executable, "-m", "impactdamper", "design", "--grid", "1x1", "--levels", "0",
                        "--samples", "2", "--verify-samples", "2", "--periods", "20", "--quiet", "--json"],
                       check=True, capture_output=True, env=env)
        t0 = time.perf_counter()
        r = subprocess.run([sys.executable, "-m", "impactdamper", "design", *args, "--quiet", "--out", tmp,
                            "--json=" + str(Path(tmp) / "design.json")], capture_output=True, text=True, env=env)
        wall = time.perf_counter() - t0
        if r.returncode != 0:
            sys.exit(f"design failed: {r.stderr}")
        import json

        j = json.loads((Path(tmp) / "design.json").read_text())
    n = j["simulations"]
    rec = j["recommended"]
    from bench import machine  # the machine line of benchmarks/RESULTS.md (same folder)

    text = "\n".join([
        "# Benchmark: `impactdamper design`", "",
        f"Machine: {machine()['text']}. "
        f"Command: `impactdamper design {' '.join(args)}` (paper's rig, steel-steel 0.7 +- 0.05 and "
        "aluminium-aluminium 0.6 +- 0.05, friction +-10 %, starts rest and limit-cycle, 400 periods per run), "
        "warm kernels.", "",
        "| measure | value |", "| --- | --- |",
        f"| simulations | {n} |", f"| wall time | {wall:.1f} s |", f"| simulations per second | {n / wall:.0f} |",
        f"| recommended | {rec['material']}, rm = {rec['rm']:.4g}, d0 = {rec['d0']:.4g} |",
        f"| its 95 % quantile of A_c/A_u (fresh samples, 95 % CI) | {rec['amplitude_quantile_over_Au']:.3f} "
        f"[{rec['ci95'][0]:.3f}, {rec['ci95'][1]:.3f}] |", ""])
    Path(a.out).write_text(text)
    print(text)


if __name__ == "__main__":
    main()
