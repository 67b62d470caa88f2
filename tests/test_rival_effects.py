"""A wrong clearance and a speed-dependent restitution move the secondary's jumps alike, and on their
own both take up either's misfit (Delta BICs within 1 % of each other on blind seed 2130). Fitted
together, the one the simulator put in still adds beside the other, and the other adds nothing
beside it. Blind-catalogue recordings (tests/blind_catalogue.py, its own simulator and effect forms:
a power-law or exponential restitution curve, a clearance off the sheet), tune-half seeds."""
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import blind_catalogue as bc  # noqa: E402

from impactdamper.runtime.diagnose import diagnose  # noqa: E402
from impactdamper.runtime.recording import load_recording  # noqa: E402


@pytest.mark.parametrize("seed, label", [(2130, "clearance_asymmetry"), (120, "restitution_velocity")])
def test_the_simulators_effect_is_the_one_that_adds_beside_its_rival(tmp_path, seed, label):
    csv, rig, sheet, truth, t = bc.write_for_test(tmp_path, seed)
    assert truth["label"] == label
    d = diagnose(load_recording(csv, rig))
    cands = {c["effect"]: c for c in d["candidates"]}
    rival = "restitution_velocity" if label == "clearance_asymmetry" else "clearance_asymmetry"
    assert d["verdict"]["effect"] == label
    if label == "clearance_asymmetry" and not cands[rival]["applicable"]:
        # the restitution curve that would take up the wrong clearance needs an impact that gives energy
        assert "above 1 an impact gives energy" in cands[rival]["note"], cands[rival]
    else:
        assert cands[label]["accepted"] and cands[rival]["accepted"]  # each alone would explain it
        b = cands[label]["beside_other"]
        assert b["other"] == rival and b["delta_bic"] > 10 >= b["other_delta_bic"]
    if label == "clearance_asymmetry":  # the sheet's clearance is off by the truth's factor
        true_over_sheet = truth["true"]["d"] / sheet["clearance_m"]
        assert abs(cands[label]["params"]["clearance_over_sheet"] / true_over_sheet - 1) < 0.02
