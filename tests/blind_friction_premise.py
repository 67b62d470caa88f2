"""Is a blind recording's `friction_higher_order` visible against the best cubic friction a refit reaches?

    python tests/blind_friction_premise.py DIR [DIR ...] --out docs/blind_friction_premise.json [--jobs 2]

The catalogue (tests/blind_catalogue.py) judges an effect visible against the effect-free model, which for
this effect is the truth's cubic Taylor friction at the belt speed. But diagnose refits alpha, beta, gamma
(the sheet's are off by up to 10 %), and a refitted cubic absorbs whatever part of the added shape is cubic
over the slips the motion visits. Here each friction_higher_order seed found in the folders' truth files is
generated again (same bits: the recording depends on its seed only), its final draw captured, and the
catalogue's own visibility metrics measured with 'off' = the least-squares cubic in the slip over the
recording's samples (exact sums, as the simulators' are reproducible), the shift of the static offset its F0
brings taken out of the mean. A recording not visible against it cannot be told from a clean recording of
that cubic by any method that refits the cubic.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import blind_catalogue as bc  # noqa: E402
from blind_sim import Diverged, Sticks, simulate  # noqa: E402


def best_cubic(sys_on, on, n):
    """(effect-free system with the least-squares cubic friction over the recording's slips, RMS of the
    true friction beyond that cubic, RMS of the added shape): normal equations summed exactly (math.fsum)
    and solved by plain elimination, so the refitted motion does not carry a CPU's LAPACK bits."""
    s = sys_on.V0 - on.y[1][1: 2 * n + 1: 2]
    h = float(np.abs(s - sys_on.V0).max())
    x = [(float(si) - sys_on.V0) / h for si in s]
    F = [sys_on.kinetic(float(si)) for si in s]
    G = [[math.fsum(xi ** (i + j) for xi in x) for j in range(4)] + [math.fsum(f * xi ** i for f, xi in zip(F, x))]
         for i in range(4)]
    for c in range(4):
        piv = max(range(c, 4), key=lambda r: abs(G[r][c]))
        G[c], G[piv] = G[piv], G[c]
        for r in range(4):
            if r != c:
                f = G[r][c] / G[c][c]
                G[r] = [a - f * b for a, b in zip(G[r], G[c])]
    a = [G[i][4] / G[i][i] for i in range(4)]  # F ~ sum a_j ((s - V0) / h)^j
    beyond = math.sqrt(math.fsum((f - sum(a[j] * xi ** j for j in range(4))) ** 2 for f, xi in zip(F, x)) / len(x))
    added = math.sqrt(math.fsum(sys_on.friction_extra_force(float(si)) ** 2 for si in s) / len(s))
    fitted = replace(sys_on, F0=a[0], F1=a[1] / h, F2=2 * a[2] / h ** 2, F3=6 * a[3] / h ** 3,
                     friction_extra=None, _extra_cache={})
    return fitted, beyond, added


def measure(seed):
    run = {}
    _, truth, *_ = bc.generate(seed, runs=run)  # the final draw's system, motion and start
    sys_on, on, st_on, t_pre = run["sys_on"], run["on"], run["st_on"], run["t_pre"]
    level = bc.plan(seed)[0]
    n = int(round(bc.DURATION * bc.FS))
    cubic, beyond, added = best_cubic(sys_on, on, n)
    T = 2 * math.pi / sys_on.omega
    tq = np.linspace(0, 3 * T, 600)
    amp = st_on["amplitude_m"]
    try:
        a = simulate(sys_on, on.y[:, 1].copy(), tq[-1] + 1e-9, tq, raise_on_stick=False).y[0]
        b = simulate(cubic, on.y[:, 1].copy(), tq[-1] + 1e-9, tq, raise_on_stick=False).y[0]
        short = float(np.sqrt(np.mean(((a - b) - np.mean(a - b)) ** 2)) / (level * amp))
        st_c = bc._stats(bc._run(cubic, run["y0"], t_pre, n, no_stick=False), t_pre, n)
        d_amp = abs(st_on["amplitude_m"] - st_c["amplitude_m"]) / st_c["amplitude_m"]
        d_mean = abs(st_on["mean_m"] - st_c["mean_m"] + (cubic.x0 - sys_on.x0)) / amp
        d_rate = (abs(st_on["impacts_per_s"] - st_c["impacts_per_s"]) / st_c["impacts_per_s"]
                  if st_c["impacts_per_s"] else 0.0)
    except (Sticks, Diverged):
        short = d_amp = d_mean = d_rate = float("nan")
    v = truth["visibility"]
    return {"id": truth["id"], "seed": seed, "level": level, "sensor": truth["sensor"], "strength": truth["strength"],
            "added_rms_over_F0": added / sys_on.F0, "beyond_best_cubic_rms_over_F0": beyond / sys_on.F0,
            "best_cubic_over_truth": {k: getattr(cubic, k) / getattr(sys_on, k) for k in ("F0", "F1", "F2", "F3")},
            "against_taylor_cubic": {"short": v["short_rms_over_noise_sigma"], "amplitude": v["amplitude_change"],
                                     "mean": v["mean_shift_over_amplitude"], "rate": v["impact_rate_change"]},
            "against_best_cubic": {"short": short, "amplitude": d_amp, "mean": d_mean, "rate": d_rate},
            "visible_against_best_cubic": bool(short > bc.VIS_SHORT or d_amp > bc.VIS_AMPLITUDE
                                               or d_mean > bc.VIS_MEAN or d_rate > bc.VIS_RATE)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folders", nargs="+", type=Path, help="catalogue folders (their truth/ files name the seeds)")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--jobs", type=int, default=1)
    a = ap.parse_args(argv)
    seeds = sorted(json.loads(f.read_text())["seed"] for d in a.folders for f in (d / "truth").glob("*.json")
                   if json.loads(f.read_text())["label"] == "friction_higher_order")
    if not seeds:
        raise SystemExit("error: no friction_higher_order recording in " + ", ".join(map(str, a.folders)))
    if a.jobs > 1:
        from multiprocessing import Pool
        with Pool(a.jobs) as pool:
            rows = pool.map(measure, seeds, chunksize=1)
    else:
        rows = [measure(s) for s in seeds]
    visible = [r["id"] for r in rows if r["visible_against_best_cubic"]]
    out = {"command": "python tests/blind_friction_premise.py " + " ".join(map(str, a.folders)) + f" --out {a.out}",
           "n": len(rows), "visible_against_best_cubic": len(visible), "visible_ids": visible,
           "thresholds": {"short": bc.VIS_SHORT, "amplitude": bc.VIS_AMPLITUDE, "mean": bc.VIS_MEAN,
                          "rate": bc.VIS_RATE}, "rows": rows}
    a.out.write_text(json.dumps(out, indent=1) + "\n")
    print(f"{len(visible)} of {len(rows)} friction_higher_order recordings visible against the best cubic: "
          + (", ".join(visible) or "none"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
