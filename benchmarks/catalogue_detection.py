"""Impacts found on blind catalogue recordings against the blind simulator's own impact list, by jump size.

    python benchmarks/catalogue_detection.py --seeds 2054 2084 2132 [--out R.md] [--json R.json]
    python benchmarks/catalogue_detection.py --from-json R.json --out R.md   (the table again from saved rows)

Each seed's recording is generated again by tests/blind_catalogue.py (a test-only simulator written apart
from runtime/) with its list of impacts. Every simulated impact's primary velocity jump is put in units of
the issue's sensitivity sigma_x sqrt(12 / N^3) / dt, N the samples to its nearer neighbour; per bin of that
ratio: how many the first detection pass finds (runtime/impacts.detect_impacts, within 3 samples) and how
many the whole detection finds (with runtime/gap_search.py's impacts between the others), and the
detections near no simulated impact. Displacement recordings with a damper only (the gap search's domain).
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
import blind_catalogue as bc  # noqa: E402

from impactdamper.runtime.baseline import build_context  # noqa: E402
from impactdamper.runtime.recording import load_recording  # noqa: E402

BINS = (0, 10, 30, 100, np.inf)
TOL = 3 / bc.FS  # s: a detection within 3 samples of a simulated impact is that impact


def one(seed, folder):
    runs = {}
    csv, rig, sheet, truth, t = bc.write_for_test(folder, seed, runs=runs)
    if truth["sensor"] != "displacement" or not sheet.get("secondary_mass_kg"):
        return None
    tp = runs["t_pre"]
    imp = [i for i in runs["on"].impacts if 0 <= i[0] - tp < bc.DURATION]
    ts = np.array([i[0] - tp for i in imp])
    dv = np.abs(np.array([i[5] - i[4] for i in imp]))
    n_near = np.minimum(np.diff(ts, prepend=-np.inf), np.diff(ts, append=np.inf)) * bc.FS
    ratio = dv / (truth["noise"]["sigma"] * np.sqrt(12 / np.maximum(n_near, 1) ** 3) * bc.FS)
    rec = load_recording(csv, rig)
    out = {"seed": seed, "label": truth["label"], "level": truth["noise"]["level"], "noise": truth["noise"]["kind"],
           "impacts": len(ts)}
    for name, ctx in (("first_pass", build_context(rec, _gap_found=[])), ("with_gaps", build_context(rec))):
        found = ctx.imp.t if ctx.imp is not None else np.zeros(0)
        hit = np.array([len(found) and np.min(np.abs(found - x)) < TOL for x in ts], bool)
        out[name] = {"found": int(len(found)), "near_none": int(sum(np.min(np.abs(ts - f)) >= TOL for f in found)),
                     "momentum_share": float(dv[hit].sum() / dv.sum()) if dv.sum() else float("nan"),
                     "by_ratio": [int(hit[(ratio >= lo) & (ratio < hi)].sum()) for lo, hi in zip(BINS[:-1], BINS[1:])]}
    out["by_ratio"] = [int(((ratio >= lo) & (ratio < hi)).sum()) for lo, hi in zip(BINS[:-1], BINS[1:])]
    return out


def table(rows, command):
    heads = [f"{lo:g}-{hi:g}" for lo, hi in zip(BINS[:-1], BINS[1:])]
    L = ["# Impacts found on blind catalogue recordings, by jump size", "",
         f"`{command}` (benchmarks/catalogue_detection.py). Per bin of a simulated impact's primary velocity jump "
         "over the sensitivity sigma_x sqrt(12 / N^3) / dt (N: samples to its nearer neighbour): how many the first "
         "detection pass finds, and how many with the gap search's impacts between the others (of how many "
         "simulated); the share of the simulated impacts' momentum found; detections near no simulated impact.", "",
         "| seed | label | noise | impacts | " + " | ".join(f"jump / sensitivity {h}: first pass, with gaps"
                                                           for h in heads) + " | momentum found | near none |",
         "| --- " * (6 + len(heads)) + "|"]
    for r in rows:
        a, b = r["first_pass"], r["with_gaps"]
        cells = [f"{p}, {q} (of {n})" for n, p, q in zip(r["by_ratio"], a["by_ratio"], b["by_ratio"])]
        L.append(f"| {r['seed']} | {r['label']} | {r['level'] * 100:g} % {r['noise']} | {r['impacts']} | "
                 + " | ".join(cells)
                 + f" | {a['momentum_share'] * 100:.0f} -> {b['momentum_share'] * 100:.0f} % | "
                   f"{a['near_none']} -> {b['near_none']} |")
    return "\n".join(L)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+")
    ap.add_argument("--from-json", type=Path, help="rows saved by an earlier --json: the table only")
    ap.add_argument("--out", type=Path, help="Markdown table")
    ap.add_argument("--json", type=Path)
    a = ap.parse_args(argv)
    if a.from_json:
        saved = json.loads(a.from_json.read_text())
        rows, command = saved["rows"], saved["command"]
    elif not a.seeds:
        ap.error("give --seeds (or --from-json)")
    else:
        rows, command = measure(a.seeds), "python benchmarks/catalogue_detection.py --seeds " + " ".join(map(str, a.seeds))
    text = table(rows, command)
    print(text)
    if a.out:
        a.out.write_text(text + "\n")
    if a.json and not a.from_json:
        a.json.write_text(json.dumps({"command": command, "rows": rows}, indent=1))


def measure(seeds):
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for s in seeds:
            r = one(s, Path(tmp))
            if r is None:
                print(f"seed {s}: not a displacement recording with a damper, skipped", file=sys.stderr)
                continue
            rows.append(r)
            print(f"seed {s}: {r['first_pass']['found']} -> {r['with_gaps']['found']} found of {r['impacts']}",
                  file=sys.stderr, flush=True)
    return rows


if __name__ == "__main__":
    main()
