"""Score `impactdamper diagnose` on a blind catalogue (tests/blind_catalogue.py).

    python tests/blind_evaluate.py DIR --out REPORT.md [--json OUT] [--timeout 300] [--subset N]

Runs `python -m impactdamper diagnose DIR/<id>.csv --rig DIR/<id>.json --json=<tmp>` on every recording (the
same Python as this script), reads the verdict and compares it with DIR/truth/<id>.json. Writes, per noise level,
a confusion matrix (truth label x verdict), the fraction named right, the false alarms (an effect named on a clean
recording, a wrong effect named, or `unexplained` on a clean one) and, for each miss, the detection limit the
output reports (`detection_limits`, else "not reported") and whether it lies above the true strength, both
in the candidate's units (tests/blind_limits.py). A crash or a timeout is counted and shown, never dropped.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from collections import Counter, defaultdict
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))
from blind_limits import limit_check  # noqa: E402  (beside this script: the truth in the limits' units)
CRASH, TIMEOUT = "(crash)", "(timeout)"
# each diagnosis on one thread: several run side by side with --jobs, and BLAS threads would fight
ONE_THREAD = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1",
                  NUMBA_NUM_THREADS="1")


def run_one(csv, rig, timeout):
    """(verdict, full output or None, note, seconds)."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "d.json"
        cmd = [sys.executable, "-m", "impactdamper", "diagnose", str(csv), "--rig", str(rig), f"--json={out}"]
        t0 = time.perf_counter()
        try:
            p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=ONE_THREAD)
        except subprocess.TimeoutExpired:
            return TIMEOUT, None, f"no verdict in {timeout} s", time.perf_counter() - t0
        dt = time.perf_counter() - t0
        if p.returncode != 0 or not out.exists():
            tail = (p.stderr.strip().splitlines() or ["(no stderr)"])[-1][:200]
            return CRASH, None, f"exit {p.returncode}: {tail}", dt
        try:
            d = json.loads(out.read_text())
        except json.JSONDecodeError as exc:
            return CRASH, None, f"unreadable JSON: {exc}", dt
    return verdict_of(d), d, "", dt


def verdict_of(d):
    v = d.get("verdict")
    if isinstance(v, dict):
        v = v.get("effect")
    return str(v) if v is not None else CRASH


def detection_limit(d, label):
    """What the output says about the smallest detectable strength of the true effect."""
    if d is None:
        return "not reported"
    lim = d.get("detection_limits")
    if lim is None and isinstance(d.get("verdict"), dict):
        lim = d["verdict"].get("detection_limits")
    if lim is None:
        return "not reported"
    if isinstance(lim, dict):
        return json.dumps(lim.get(label, lim), default=str)[:160]
    if isinstance(lim, list):
        hits = [x for x in lim if isinstance(x, dict) and label in (x.get("effect"), x.get("candidate"))]
        return json.dumps(hits[0] if hits else lim, default=str)[:160]
    return str(lim)[:160]


def candidate_limits(d, label):
    """The detection limits diagnose states for the candidate of the true effect (a dict) or None."""
    if d is None:
        return None
    lim = (d.get("detection_limits") or {}).get(label)
    if lim is None:
        lim = next((c.get("detection_limit") for c in d.get("candidates", []) if c.get("effect") == label), None)
    return lim if isinstance(lim, dict) else None


def classify(label, verdict):
    if verdict == label:
        return "right"
    if verdict in (CRASH, TIMEOUT):
        return "failed"
    if label == "none":
        return "false_alarm"  # an effect or `unexplained` on a clean recording
    if verdict not in ("none", "unexplained"):
        return "false_alarm"  # a wrong effect named
    return "miss"


def evaluate(folder: Path, timeout, subset=None, log=print, jobs=1, keep=None):
    """Rows in id order; `jobs` recordings diagnosed at once (each in its own process, one BLAS thread);
    with `keep` (a folder), each recording's full diagnose output is written there as <id>.json."""
    from concurrent.futures import ThreadPoolExecutor

    rows = []
    ids = sorted(p.stem for p in (folder / "truth").glob("*.json"))[:subset]
    with ThreadPoolExecutor(max(1, jobs)) as pool:
        runs = pool.map(lambda rid: run_one(folder / f"{rid}.csv", folder / f"{rid}.json", timeout), ids)
        for i, (rid, res) in enumerate(zip(ids, runs)):
            rows.append(_row(folder, rid, res))
            if keep is not None and res[1] is not None:
                Path(keep).mkdir(parents=True, exist_ok=True)
                (Path(keep) / f"{rid}.json").write_text(json.dumps(res[1], default=str))
            r = rows[-1]
            log(f"[{i + 1}/{len(ids)}] {rid}: {r['label']} -> {r['verdict']} ({r['outcome']}, {r['seconds']:.1f} s)")
    return rows


def _row(folder, rid, res):
    """One scored row: the truth beside the verdict."""
    truth = json.loads((folder / "truth" / f"{rid}.json").read_text())
    verdict, d, note, dt = res
    row = {"id": rid, "label": truth["label"], "level": truth["noise"]["level"], "sensor": truth["sensor"],
           "rig": truth["rig"], "strength": truth["strength"], "verdict": verdict, "note": note,
           "seconds": round(dt, 2)}
    row["outcome"] = classify(row["label"], verdict)
    if row["outcome"] == "miss":
        row["detection_limit"] = detection_limit(d, row["label"])
        row["limit_check"] = limit_check(truth, candidate_limits(d, row["label"]))
    sim = (d or {}).get("simulation_check") or {}
    for key in ("baseline", "augmented"):  # each simulation's distance to the recording (runtime/simulation_check)
        if isinstance(sim.get(key), dict) and sim[key].get("distance_to_recording") is not None:
            row[f"{key}_distance"] = sim[key]["distance_to_recording"]
    vis = ((d or {}).get("baseline") or {}).get("impact_visibility")
    if vis:  # how many of the model's impacts this recording's noise lets any detector see
        row["impacts_visible_fraction"] = vis.get("visible_fraction")
        row["impacts_median_z"] = vis.get("median_z")
        row["impacts_detected"] = vis.get("detected")
        row["impacts_simulated"] = vis.get("impacts")
    return row


def visibility_table(rows):
    """Per noise level and sensor, over the damper recordings: the share of the baseline's simulated
    impacts whose jumps this recording's noise would let a detector see (median over recordings)."""
    import statistics

    L = ["| noise | sensor | damper recordings | impacts visible (median share) | median jump / its standard error |",
         "| --- | --- | --- | --- | --- |"]
    out = {}
    for lev in sorted({r["level"] for r in rows}):
        for sensor in sorted({r["sensor"] for r in rows}):
            rs = [r for r in rows if r["level"] == lev and r["sensor"] == sensor
                  and r.get("impacts_visible_fraction") is not None]
            if rs:
                f = statistics.median(r["impacts_visible_fraction"] for r in rs)
                z = statistics.median(r["impacts_median_z"] for r in rs)
                out[f"{lev * 100:g} % {sensor}"] = {"n": len(rs), "visible_fraction": f, "median_z": z}
                L.append(f"| {lev * 100:g} % | {sensor} | {len(rs)} | {f * 100:.0f} % | {z:.3g} |")
    return L, out


def summarize(rows):
    by_level = defaultdict(list)
    for r in rows:
        by_level[r["level"]].append(r)
    out = {}
    for lev, rs in sorted(by_level.items()):
        c = Counter(r["outcome"] for r in rs)
        out[f"{lev * 100:g} %"] = {"n": len(rs), "right": c["right"], "fraction_right": c["right"] / len(rs),
                                   "false_alarms": c["false_alarm"], "misses": c["miss"], "failed": c["failed"],
                                   **miss_limits(rs)}
    c = Counter(r["outcome"] for r in rows)
    out["all"] = {"n": len(rows), "right": c["right"], "fraction_right": c["right"] / max(len(rows), 1),
                  "false_alarms": c["false_alarm"], "misses": c["miss"], "failed": c["failed"], **miss_limits(rows)}
    return out


def miss_limits(rows):
    """The misses split by what the stated detection limit says about them: above the true strength (the
    recording could not reveal it), below (it could, and diagnose did not name it), not determinable (the
    output says no limit can be given: noise level unknown, impacts lost), or no comparable limit."""
    checks = [r.get("limit_check") or {} for r in rows if r["outcome"] == "miss"]
    return {"misses_limit_above_truth": sum(1 for c in checks if c.get("comparable") and c["above"]),
            "misses_limit_below_truth": sum(1 for c in checks if c.get("comparable") and not c["above"]),
            "misses_limit_not_determinable": sum(1 for c in checks if c.get("not_determinable")),
            "misses_no_comparable_limit": sum(1 for c in checks if not c.get("comparable")
                                              and not c.get("not_determinable"))}


def code_version():
    try:
        p = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=REPO, timeout=10)
        return p.stdout.strip() or "an unknown commit"
    except (OSError, subprocess.TimeoutExpired):
        return "an unknown commit"


def report_md(rows, folder, cmd, detail=False):
    labels = sorted({r["label"] for r in rows}, key=lambda s: (s != "none", s))
    verdicts = sorted({r["verdict"] for r in rows} | set(labels), key=lambda s: (s != "none", s == "unexplained", s))
    summ = summarize(rows)
    L = ["# Blind catalogue: diagnose scored", "",
         f"Made by `{cmd}` on `{folder}` ({len(rows)} recordings), diagnose of the checkout at {code_version()}. "
         "Design: docs/blind_catalogue_design.md.",
         "A false alarm is an effect named on a clean recording, a wrong effect named, or `unexplained` on a "
         "clean one; a crash or timeout is counted as failed.", "",
         "| noise | n | named right | fraction | false alarms | misses | failed |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for k, s in summ.items():
        L.append(f"| {k} | {s['n']} | {s['right']} | {s['fraction_right'] * 100:.0f} % | {s['false_alarms']} | "
                 f"{s['misses']} | {s['failed']} |")
    L += ["", "Misses against the detection limit diagnose states for the true effect's candidate (the truth converted "
          "to the candidate's units by tests/blind_limits.py): above the true strength, the recording could not "
          "reveal the effect; below it, it could and diagnose did not name it.", "",
          "| noise | misses | limit above the truth | limit below the truth | limit not determinable | "
          "no comparable limit |", "| --- | --- | --- | --- | --- | --- |"]
    for k, s in summ.items():
        L.append(f"| {k} | {s['misses']} | {s['misses_limit_above_truth']} | {s['misses_limit_below_truth']} | "
                 f"{s['misses_limit_not_determinable']} | {s['misses_no_comparable_limit']} |")
    L += ["", "| sensor | n | named right | false alarms | misses | failed |", "| --- | --- | --- | --- | --- | --- |"]
    for sensor in sorted({r["sensor"] for r in rows}):
        c = Counter(r["outcome"] for r in rows if r["sensor"] == sensor)
        L.append(f"| {sensor} | {sum(c.values())} | {c['right']} | {c['false_alarm']} | {c['miss']} | {c['failed']} |")
    for lev in sorted({r["level"] for r in rows}):
        rs = [r for r in rows if r["level"] == lev]
        L += ["", f"## Noise {lev * 100:g} % of the amplitude: truth (rows) x verdict (columns)", "",
              "| truth \\ verdict | " + " | ".join(verdicts) + " |", "| --- |" + " --- |" * len(verdicts)]
        for lab in labels:
            cnt = Counter(r["verdict"] for r in rs if r["label"] == lab)
            if sum(cnt.values()):
                L.append(f"| {lab} | " + " | ".join(str(cnt.get(v, "")) for v in verdicts) + " |")
    vis_lines, _ = visibility_table(rows)
    if len(vis_lines) > 2:
        L += ["", "## Impacts the noise lets any detector see", "",
              "Per damper recording, the baseline simulated like it (runtime/null_model.impact_visibility): each "
              "impact's velocity jump over its standard error at this recording's noise, and the chance it passes "
              "the detector's threshold. Where most are invisible, diagnose says its detection limits are not "
              "determinable.", ""] + vis_lines
    bad = sorted((r for r in rows if r["outcome"] != "right"), key=lambda r: (r["level"], r["label"], r["verdict"]))
    if bad:
        # without --detail no ids or strengths: the held-out half's truth stays out of the committed report
        head = ["id", "strength"] if detail else []
        L += ["", "## Not named right", "",
              "| " + " | ".join(head + ["noise", "sensor", "truth", "verdict", "outcome", "limit vs truth",
                                        "detection limit reported / note"]) + " |",
              "|" + " --- |" * (len(head) + 7)]
        for r in bad:
            cells = ([r["id"], f"{r['strength']:.3g}"] if detail else []) + [
                f"{r['level'] * 100:g} %", r["sensor"], r["label"], r["verdict"], r["outcome"],
                limit_words(r.get("limit_check"), detail),
                (r.get("detection_limit") or r["note"] or "").replace("|", "/")]
            L.append("| " + " | ".join(cells) + " |")
    secs = [r["seconds"] for r in rows]
    if secs:
        L += ["", f"diagnose wall time per recording: median {sorted(secs)[len(secs) // 2]:.1f} s, "
                  f"max {max(secs):.1f} s (shared machine: noisy)."]
    return "\n".join(L) + "\n"


def limit_words(check, detail):
    """A miss's limit against its truth, in words (the true value only with --detail: held-out truth stays out)."""
    if not check:
        return ""
    if not check.get("comparable"):
        return check.get("why", "")
    words = "above" if check["above"] else "below"
    return f"{words} ({check['key']}: limit {check['limit']:.3g}" + (f", true {check['true']:.3g})" if detail else ")")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", help="a catalogue folder (with truth/)")
    ap.add_argument("--out", required=True, help="report, Markdown")
    ap.add_argument("--json", help="rows and summary as JSON")
    ap.add_argument("--timeout", type=float, default=300.0, help="seconds per recording")
    ap.add_argument("--subset", type=int, help="only the first N recordings")
    ap.add_argument("--jobs", type=int, default=1, help="recordings diagnosed at once")
    ap.add_argument("--keep", help="a folder to keep each recording's full diagnose output in (<id>.json)")
    ap.add_argument("--detail", action="store_true",
                    help="name the recordings and their true strengths in the report (not for a held-out half)")
    a = ap.parse_args(argv)
    folder = Path(a.folder)
    if not (folder / "truth").is_dir():
        print(f"error: {folder}: no truth/ folder (make one with tests/blind_catalogue.py)", file=sys.stderr)
        return 2
    rows = evaluate(folder, a.timeout, a.subset, log=lambda m: print(m, file=sys.stderr, flush=True), jobs=a.jobs,
                    keep=a.keep)
    cmd = "python tests/blind_evaluate.py " + " ".join(argv if argv is not None else sys.argv[1:])
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(report_md(rows, folder, cmd, a.detail))
    if a.json:  # every row, ids and strengths included
        Path(a.json).write_text(json.dumps({"summary": summarize(rows), "impact_visibility": visibility_table(rows)[1],
                                            "rows": rows}, indent=1) + "\n")
    print(json.dumps(summarize(rows)["all"]), file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
