"""simulate --write-recording: a rig's simulated motion as a recording, read back by the tool's own reader, and the
identify chain's measured-vs-simulated amplitudes measured alike; warnings where a model leaves its domain."""
import json
import math

import numpy as np
import pytest

from impactdamper.cli.main import main
from impactdamper.runtime.chain import measured_motion, simulated_motion
from impactdamper.runtime.diagnose import unphysical
from impactdamper.runtime.recording import RigSheet, load_recording

RIG = {"primary_mass_kg": 0.5, "spring_stiffness_N_per_m": 2000.0, "static_offset_m": 0.001,
       "secondary_mass_kg": 0.05, "clearance_m": 0.0024, "restitution": 0.7}


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    d = tmp_path_factory.mktemp("wr")
    (d / "rig.json").write_text(json.dumps(RIG))
    assert main(["simulate", "--rig", str(d / "rig.json"), "--write-recording", str(d / "rec.csv"),
                 "--seconds", "8", "--sampling-Hz", "1500", "--json=" + str(d / "out.json")]) == 0
    return d


def test_the_recording_is_in_si_at_the_rigs_scales(recording):
    rec = load_recording(recording / "rec.csv")  # the sheet beside it
    assert rec.rig.secondary_mass_kg == pytest.approx(0.05) and rec.rig.clearance_m == pytest.approx(0.0024)
    t, X = rec.time, rec.displacement
    assert len(t) == 8 * 1500 + 1 and np.diff(t) == pytest.approx(1 / 1500, rel=1e-6)
    # the motion oscillates about the static offset at about the natural frequency sqrt(k/M)
    f = np.fft.rfftfreq(len(X), t[1]) [1:]
    peak = f[np.argmax(np.abs(np.fft.rfft(X - X.mean()))[1:])]
    assert peak == pytest.approx(math.sqrt(2000 / 0.5) / (2 * math.pi), rel=0.1)
    assert abs(X.mean() - 0.001) < 0.5 * 0.001


def test_measured_and_simulated_amplitudes_are_one_measure(recording):
    # the same model on both sides: the recording's median-cycle amplitude and the simulation's must agree to
    # within the cycle-to-cycle scatter of an irregular impacting motion (80 vs 100 cycles: 10-15 % here);
    # simulate's half peak-to-peak of the whole window, what the chain compared before, is 2.8x a typical cycle
    rec = load_recording(recording / "rec.csv")
    meas = measured_motion(rec, math.sqrt(2000 / 0.5))
    sim = simulated_motion(RigSheet(**{k: v for k, v in json.loads((recording / "rec.json").read_text()).items()
                                       if k != "source"}))
    assert sim["amplitude_m"] == pytest.approx(meas["amplitude_m"], rel=0.25)
    assert sim["half_peak_to_peak_m"] > 2 * sim["amplitude_m"]
    assert sim["amplitude_measure"] == meas["amplitude_measure"]


def test_identify_warns_on_a_sheet_with_a_damper(recording, capsys):
    assert main(["identify", str(recording / "rec.csv"), "--json"]) == 0
    assert any("impact damper" in w for w in json.loads(capsys.readouterr().out)["warnings"])


def test_a_motion_faster_than_the_belt_is_flagged(tmp_path, capsys):
    (tmp_path / "r.json").write_text(json.dumps({**RIG, "belt_speed_m_per_s": 0.005}))
    assert main(["limit-cycle", "--rig", str(tmp_path / "r.json"), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    # A1 x0 omega = 2.46 mm x 63.2 rad/s = 0.156 m/s > 5 mm/s: the slider would stick
    assert any("belt speed" in w for w in d["warnings"])
    (tmp_path / "r.json").write_text(json.dumps({**RIG, "belt_speed_m_per_s": 0.5}))
    assert main(["limit-cycle", "--rig", str(tmp_path / "r.json"), "--json"]) == 0
    assert "warnings" not in json.loads(capsys.readouterr().out)


def test_unphysical_baselines_are_flagged():
    assert unphysical({"alpha": -0.04, "gamma": 0.0088, "rm": 0.1, "chi": 0.7}) == []
    assert len(unphysical({"alpha": -0.04, "gamma": -0.002})) == 1  # no limit cycle: the cubic term must saturate
    assert len(unphysical({"alpha": 0.01, "gamma": 0.01})) == 1  # not self-excited
    assert len(unphysical({"alpha": -0.04, "gamma": 0.01, "rm": 0.1, "chi": 1.3})) == 1


def test_diagnose_calls_the_models_own_recording_clean_and_says_where_each_value_comes_from(recording, capsys):
    # the paper's model simulated on this rig (no noise): nothing is left out, so `none`; the text names the
    # baseline's sources, the sheet's clearance among them
    assert main(["diagnose", str(recording / "rec.csv")]) == 0
    out = capsys.readouterr().out
    assert out.startswith("verdict: none")
    assert "x0 1 mm (from the rig sheet)" in out and "clearance 2.4 mm (from the rig sheet)" in out


def test_write_recording_needs_a_rig_and_keeps_the_sheet(tmp_path, capsys):
    assert main(["simulate", "--d0", "1", "--rm", "0.1", "--chi", "0.7", "--write-recording",
                 str(tmp_path / "x.csv")]) == 2
    assert "needs --rig" in capsys.readouterr().err
    (tmp_path / "rig.json").write_text(json.dumps(RIG))
    assert main(["simulate", "--rig", str(tmp_path / "rig.json"), "--write-recording", str(tmp_path / "rig.csv")]) == 2
    assert "would overwrite the rig sheet" in capsys.readouterr().err
    assert json.loads((tmp_path / "rig.json").read_text()) == RIG
