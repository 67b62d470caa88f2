"""tests/blind_flight_gains.py: which recordings count as impacts mostly seen, and how candidates are classed."""
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
import blind_flight_gains as bfg  # noqa: E402

from impactdamper.runtime.verdict import MOSTLY_SEEN


def _write(cat, kept, rid, label, vis, lower_bound=False, cands=()):
    (cat / "truth").mkdir(parents=True, exist_ok=True)
    kept.mkdir(parents=True, exist_ok=True)
    (cat / "truth" / f"{rid}.json").write_text(json.dumps({"label": label}))
    d = {"verdict": {"effect": "none"}, "baseline": {"impact_visibility": vis, "noise": {"sigma_is_lower_bound": lower_bound}},
         "candidates": [dict(effect=e, applicable=True, group=g, gain=a, cv_gain=b) for e, g, a, b in cands]}
    (kept / f"{rid}.json").write_text(json.dumps(d))


def test_only_recordings_with_impacts_mostly_seen_and_flight_laws_count(tmp_path):
    cat, kept = tmp_path / "cat", tmp_path / "kept"
    seen = {"impacts": 100, "visible": 90, "visible_fraction": 0.9, "detected": 85}
    _write(cat, kept, "a", "none", seen, cands=[("spring_nonlinearity", "free_flight", 0.02, 0.01),
                                               ("restitution_velocity", "impact_law", 0.5, 0.5)])
    _write(cat, kept, "b", "spring_nonlinearity", seen, cands=[("spring_nonlinearity", "free_flight", 0.4, 0.3),
                                                               ("friction_higher_order", "free_flight", 0.1, 0.2)])
    hidden = dict(seen, visible_fraction=MOSTLY_SEEN - 0.05)
    _write(cat, kept, "c", "none", hidden, cands=[("spring_nonlinearity", "free_flight", 0.5, 0.5)])
    _write(cat, kept, "d", "none", seen, lower_bound=True, cands=[("spring_nonlinearity", "free_flight", 0.5, 0.5)])
    rows = bfg.table([(cat, kept)])
    assert sorted((r["id"], r["class"]) for r in rows) == [("a", "clean"), ("b", "true effect"), ("b", "wrong effect")]
    out = tmp_path / "s.json"
    assert bfg.main([f"{cat}:{kept}", "--json", str(out)]) == 0
    s = json.loads(out.read_text())["summary"]
    assert s["clean"]["largest_min_gain"] == 0.01 and s["true effect"]["largest_min_gain"] == 0.3
    assert s["wrong effect"]["where"] == "b friction_higher_order"
