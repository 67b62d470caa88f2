"""Benchmark of `impactdamper diagnose` (part of `make bench`; issue 11's speed target: a 24 s, 2 kHz
recording diagnosed in under 30 s on one core, warm).

    python benchmarks/bench_diagnose.py --out benchmarks/RESULTS_diagnose.md [--quick]

The recordings come from the test-only simulator (tests/diagnose_catalogue.py: solve_ivp, its own force
laws): the paper's rig with a damper (m = 56 g: rm = 0.1; d = 24 mm: d0 = 1.2; chi = 0.75, as tests/test_diagnose.py) and without, 3 um of white noise
and 5 spikes; and the blind tune seed 44 (tests/blind_catalogue.py: a power-law restitution at 0.3 % noise)
simulated for 24 s instead of 10, a recording whose candidates include a near miss, refitted on the null
model's replicates (runtime/null_gains.py), the slowest path diagnose takes. Each is diagnosed by the CLI in a fresh process with one thread (NUMBA_NUM_THREADS,
OMP/OPENBLAS_NUM_THREADS = 1) after one warm-up run (numba's on-disk cache filled); the minimum of the
repeats is reported, start-up included.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
DAMP = dict(m=0.056, d=0.024, chi=0.75)
sys.path.insert(0, str(HERE.parent / "tests"))
sys.path.insert(0, str(HERE))


def _timed(csv, rig, tmp, env, repeats):
    """(wall times of `repeats` CLI runs of diagnose after one warm-up run (numba's cache), its output)."""
    cmd = [sys.executable, "-m", "impactdamper", "diagnose", str(csv), *(["--rig", str(rig)] if rig else []),
           f"--json={tmp / 'd.json'}"]
    subprocess.run(cmd, check=True, capture_output=True, env=env)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True, env=env)
        times.append(time.perf_counter() - t0)
    return times, json.loads((tmp / "d.json").read_text())


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="benchmarks/RESULTS_diagnose.md")
    ap.add_argument("--quick", action="store_true", help="6 s recordings, one repeat (a check, not the benchmark)")
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args(argv)
    from diagnose_catalogue import PAPER, simulate, write

    from bench import machine

    duration = 6.0 if a.quick else 24.0
    repeats = 1 if a.quick else a.repeats
    env = dict(os.environ, NUMBA_NUM_THREADS="1", OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1",
               MKL_NUM_THREADS="1")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for name, damper in (("with damper", DAMP), ("without damper", None)):
            t, X = simulate(PAPER, duration=duration, damper=damper, noise=3e-6, seed=11)
            csv = write(tmp, name.replace(" ", "_"), t, X, PAPER, damper)
            times, d = _timed(csv, None, tmp, env, repeats)
            rows.append((name, len(t), min(times), max(times), d["verdict"]["effect"], d["baseline"]["impacts"]))
        import blind_catalogue as bc

        bc.DURATION = duration  # the seed's draws do not depend on the length; its simulation runs longer
        csv, rig, sheet, truth, t = bc.write_for_test(tmp, 44)
        times, d = _timed(csv, rig, tmp, env, repeats)
        near = [c["effect"] for c in d["candidates"] if "null_gains" in c]
        rows.append((f"blind seed 44 ({truth['label']}, near miss: {', '.join(near) or 'none'})", len(t), min(times),
                     max(times), d["verdict"]["effect"], d["baseline"]["impacts"]))
    target = 30.0
    lines = ["# Benchmark: `impactdamper diagnose`", "",
             f"Machine: {machine()['text']}; load average at the start {machine()['load']:.2f}. "
             f"Recordings of {duration:g} s at 2 kHz from tests/diagnose_catalogue.py (3 um noise, 5 spikes) and "
             f"tests/blind_catalogue.py (seed 44, simulated {duration:g} s); one "
             f"thread; warm (after one run); minimum of {repeats} runs of the CLI, start-up included.", "",
             "| recording | samples | wall (min) | wall (max) | verdict | impacts found |", "| --- | --- | --- | --- | --- | --- |"]
    for name, n, tmin, tmax, verdict, imp in rows:
        lines.append(f"| {name} | {n} | {tmin:.1f} s | {tmax:.1f} s | {verdict} | {imp} |")
    worst = max(r[2] for r in rows)
    lines += ["", f"Target (24 s recording, one core, warm): under {target:.0f} s: "
              + ("met" if worst < target and not a.quick else "NOT met" if not a.quick else "quick mode, not judged")
              + f" (slowest {worst:.1f} s).", ""]
    text = "\n".join(lines)
    Path(a.out).write_text(text)
    Path(a.out).with_suffix(".json").write_text(json.dumps(
        {"duration_s": duration, "quick": a.quick, "target_s": target, "slowest_s": worst,
         "rows": [dict(zip(("recording", "samples", "wall_min_s", "wall_max_s", "verdict", "impacts"), r)) for r in rows]},
        indent=1) + "\n")
    print(text)


if __name__ == "__main__":
    main()
