"""What free-flight laws gain on blind recordings whose impacts are mostly seen (runtime/verdict.py's
impacts_mostly_seen rule), from diagnose outputs kept by `blind_evaluate.py --keep DIR`:

    python tests/blind_flight_gains.py CATALOGUE_DIR:KEPT_DIR [...] [--json OUT]

Per recording with a damper whose impacts are mostly seen (MOSTLY_SEEN of the baseline's simulated
impacts above the noise, that share found, the noise level not a lower bound), the largest
min(fitted, held-out) RMS gain of any free-flight candidate, split by the truth: on clean recordings
(what the rule must stay above), for the true effect, and for a wrong effect.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from types import SimpleNamespace

from impactdamper.runtime.verdict import impacts_mostly_seen


def mostly_seen(d) -> bool:
    """verdict.impacts_mostly_seen on a diagnose output (its visibility is there only for a damper rig)."""
    b = d.get("baseline", {})
    v = b.get("impact_visibility")
    ff = (b.get("groups") or {}).get("free_flight")
    ctx = SimpleNamespace(visibility=v, noise=SimpleNamespace(lower_bound=bool((b.get("noise") or {}).get("sigma_is_lower_bound"))),
                          rec=SimpleNamespace(rig=SimpleNamespace(has_damper=v is not None)),
                          groups={"free_flight": SimpleNamespace(misfit=ff["misfit"])} if ff else {})
    return impacts_mostly_seen(ctx)


def table(pairs):
    rows = []
    for cat, kept in pairs:
        for f in sorted(Path(kept).glob("*.json")):
            truth = json.loads((Path(cat) / "truth" / f.name).read_text())
            d = json.loads(f.read_text())
            if not mostly_seen(d):
                continue
            for c in d.get("candidates", []):
                if not c.get("applicable") or c.get("group") != "free_flight" or c["effect"] == "track_friction":
                    continue
                cls = ("clean" if truth["label"] == "none" else "true effect" if c["effect"] == truth["label"]
                       else "wrong effect")
                rows.append({"id": f.stem, "label": truth["label"], "effect": c["effect"], "class": cls,
                             "gain": c["gain"], "cv_gain": c["cv_gain"], "named": d["verdict"]["effect"] == c["effect"]})
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("pairs", nargs="+", help="CATALOGUE_DIR:KEPT_DIR")
    ap.add_argument("--json", help="every row and the summary, JSON")
    a = ap.parse_args(argv)
    rows = table([p.split(":", 1) for p in a.pairs])
    summary = {}
    for cls in ("clean", "true effect", "wrong effect"):
        sel = [r for r in rows if r["class"] == cls]
        best = max(sel, key=lambda r: min(r["gain"], r["cv_gain"]), default=None)
        summary[cls] = {"recordings": len({r["id"] for r in sel}),
                        "largest_min_gain": None if best is None else min(best["gain"], best["cv_gain"]),
                        "where": None if best is None else f"{best['id']} {best['effect']}"}
        largest = "none" if best is None else f"{summary[cls]['largest_min_gain']:.4f} ({summary[cls]['where']})"
        print(f"{cls:12s} {summary[cls]['recordings']:3d} recordings; largest min(gain, held-out gain) {largest}")
    if a.json:
        Path(a.json).write_text(json.dumps({"summary": summary, "rows": rows}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
