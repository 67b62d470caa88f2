"""The track's friction profile (runtime/track_friction.py) is not read from an accelerometer: its
displacement is a double integral whose slow wander a non-stationary offset takes up as well."""
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
import blind_catalogue as bc  # noqa: E402

from impactdamper.runtime.diagnose import diagnose  # noqa: E402
from impactdamper.runtime.recording import load_recording  # noqa: E402


def test_a_clean_accelerometer_is_not_given_a_track_profile(tmp_path):
    """Held-out seed 6359 (scored once with 75714c3, its false alarm: a clean accelerometer of the third rig
    without a damper, 1 % band-limited noise, drawn by tests/blind_catalogue.py's own simulator): its free
    flights misfit 5.3 x the noise level, and the 81-knot track profile took 66 % of that off (68 % held
    out), named `track_friction`. The simulator has no track friction; the candidate is not applicable on an
    accelerometer, and the recording is not named."""
    csv, rig, _, truth, _ = bc.write_for_test(tmp_path, 6359)
    assert truth["label"] == "none" and truth["sensor"] == "acceleration" and truth["true"]["m"] == 0
    d = json.loads(json.dumps(diagnose(load_recording(csv, rig))))
    assert d["verdict"]["effect"] == "none", d["verdict"]
    tf = {c["effect"]: c for c in d["candidates"]}["track_friction"]
    assert not tf["applicable"] and "accelerometer" in tf["note"]
