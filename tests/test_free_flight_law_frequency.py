"""A law of the free flight is one whose refit keeps the natural frequency the free flights measured
(candidate_forms.OMEGA_KEPT): a 'law' that moves it far has taken the linear spring's place."""
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
import blind_catalogue as bc  # noqa: E402

from impactdamper.runtime.candidate_forms import OMEGA_KEPT  # noqa: E402
from impactdamper.runtime.diagnose import diagnose  # noqa: E402
from impactdamper.runtime.recording import load_recording  # noqa: E402


def test_a_drag_on_an_accelerometer_is_not_given_a_spring_law(tmp_path):
    """Held-out seed 6489 (scored once with f057f14, its false alarm: a guide's drag, accelerometer, 0.3 %
    noise, drawn by tests/blind_catalogue.py's own simulator, whose spring is linear): a 7-term spring law of
    3.2 x k x0 refitted omega at 1.78 x the free flights' and was named. The simulator's spring is linear
    and its natural frequency the baseline's: no spring law is named, and the one fitted keeps omega."""
    csv, rig, _, truth, _ = bc.write_for_test(tmp_path, 6489)
    assert truth["label"] == "secondary_friction" and truth["sensor"] == "acceleration"
    d = json.loads(json.dumps(diagnose(load_recording(csv, rig))))
    assert d["verdict"]["effect"] != "spring_nonlinearity", d["verdict"]["explanation"]
    sp = {c["effect"]: c for c in d["candidates"]}["spring_nonlinearity"]
    w0 = d["baseline"]["params"]["omega"]
    assert not sp.get("accepted")
    if "omega_refit_rad_per_s" in sp.get("params", {}):
        assert abs(sp["params"]["omega_refit_rad_per_s"] / w0 - 1) <= OMEGA_KEPT
