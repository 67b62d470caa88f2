"""diagnose on a catalogue of recordings it has not seen: each concealed effect named, clean ones `none`.

The recordings come from tests/diagnose_catalogue.py (solve_ivp, SI, its own force laws), with noise,
impulsive spikes and a start-up transient (each run starts 1.5 x0 off equilibrium). The tool is
told only the nominal rig sheet.
"""
import json
import time
import zlib
from pathlib import Path

import pytest
from diagnose_catalogue import OTHER, PAPER, simulate, write

from impactdamper.cli.main import main
from impactdamper.runtime.diagnose import diagnose
from impactdamper.runtime.paths import stickslip_data
from impactdamper.runtime.recording import load_recording

DAMP = dict(m=0.056, d=0.024, chi=0.75)  # rm = 0.1, d0 = 1.2
DAMP_OTHER = dict(m=0.036, d=0.0096, chi=0.8)  # rm = 0.12, d0 = 0.8
STICK_PAPER = dict(PAPER, V0=0.66)  # belt slower than the motion's peak velocity
STICK_OTHER = dict(OTHER, V0=0.35)

# name, rig, damper, concealed effect, magnitude, noise (m), expected verdict
CATALOGUE = [
    ("clean, paper rig", PAPER, None, None, 0, 1e-5, "none"),
    ("clean, other rig", OTHER, None, None, 0, 1e-5, "none"),
    ("stick-slip, paper rig", STICK_PAPER, None, "stick_slip", 0.1, 1e-5, "stick_slip"),
    ("stick-slip, other rig", STICK_OTHER, None, "stick_slip", 0.2, 1e-5, "stick_slip"),
    ("cubic spring 0.02", PAPER, None, "spring_nonlinearity", 0.02, 1e-5, "spring_nonlinearity"),
    ("cubic spring 0.05, other rig", OTHER, None, "spring_nonlinearity", 0.05, 1e-5, "spring_nonlinearity"),
    ("friction u'^5 0.05", PAPER, None, "friction_higher_order", 0.05, 1e-5, "friction_higher_order"),
    ("friction u'^5 0.1, other rig", OTHER, None, "friction_higher_order", 0.1, 1e-5, "friction_higher_order"),
    ("clean, damper", PAPER, DAMP, None, 0, 3e-6, "none"),
    ("clean, damper, other rig", OTHER, DAMP_OTHER, None, 0, 3e-6, "none"),
    ("guide drag mu 0.3", PAPER, DAMP, "secondary_friction", 0.3, 3e-6, "secondary_friction"),
    ("guide drag mu 0.15", PAPER, DAMP, "secondary_friction", 0.15, 3e-6, "secondary_friction"),
    ("restitution falls 0.3 per m/s", PAPER, DAMP, "restitution_velocity", 0.3, 3e-6, "restitution_velocity"),
    ("restitution falls 0.15 per m/s", PAPER, DAMP, "restitution_velocity", 0.15, 3e-6, "restitution_velocity"),
    ("contact 8 ms", PAPER, DAMP, "contact_compliance", 0.008, 3e-6, "contact_compliance"),
    ("contact 5 ms", PAPER, DAMP, "contact_compliance", 0.005, 3e-6, "contact_compliance"),
    # both walls shifted together: every flight, hence the primary's motion, is unchanged (unobservable)
    ("walls off-centre by 0.3 d/2", PAPER, DAMP, "clearance_asymmetry", 0.3, 3e-6, "none"),
    ("cubic spring 0.05, damper", PAPER, DAMP, "spring_nonlinearity", 0.05, 3e-6, "spring_nonlinearity"),
]
SHEET_WRONG = ("clearance on the sheet 17 % short", PAPER, DAMP, None, 0, 3e-6, "clearance_asymmetry")
# on the other rig (d0 = 0.8, 3.5 impacts per cycle): a known miss until the impact law's noise model
# took each impact time's own error (runtime/impacts.py, impact_law_residuals)
CATALOGUE.append(("restitution falls 0.4 per m/s, other rig", OTHER, DAMP_OTHER, "restitution_velocity", 0.4, 3e-6,
                  "restitution_velocity"))

def _run(tmp, case, sheet_damper=None):
    name, rig, damper, effect, mag, noise, _ = case
    t, X = simulate(rig, damper=damper, effect=effect, magnitude=mag, noise=noise,
                    seed=zlib.crc32(name.encode()) % 1000)
    csv = write(tmp, "rec", t, X, rig, sheet_damper or damper)
    t0 = time.time()
    d = diagnose(load_recording(csv))
    return d, time.time() - t0


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    out = {}
    for case in CATALOGUE:
        out[case[0]] = _run(tmp_path_factory.mktemp("c"), case)
    out[SHEET_WRONG[0]] = _run(tmp_path_factory.mktemp("c"), SHEET_WRONG, sheet_damper=dict(DAMP, d=0.020))
    rate = sum(out[c[0]][0]["verdict"]["effect"] == c[6] for c in CATALOGUE + [SHEET_WRONG]) / (len(CATALOGUE) + 1)
    (Path(__file__).parent / ".." / "benchmarks").mkdir(exist_ok=True)
    print(f"\ndetection rate over the catalogue: {rate * 100:.0f} % of {len(CATALOGUE) + 1}")
    return out


# the thresholds are chosen on the blind catalogue's tune halves (runtime/verdict.py); since the impact
# law's errors are propagated through the flights (runtime/impacts.impact_law_residuals), clean recordings
# misfit less there and this catalogue's effects are all above the limit. Its cases diagnose misses, each a
# strict xfail with its reason (none at present: the guide drag of mu 0.3 was one while the gap search took
# the loose mass starting to ride on its guide for impacts, until it tested a step of the acceleration
# anywhere in the gap against the velocity jump, runtime/gap_search._jump_beats_any_step)
KNOWN_MISSES = {}


def _param(case):
    if case[0] in KNOWN_MISSES:
        return pytest.param(case, marks=pytest.mark.xfail(reason=KNOWN_MISSES[case[0]], strict=True))
    return case


@pytest.mark.parametrize("case", [_param(c) for c in CATALOGUE + [SHEET_WRONG]],
                         ids=[c[0] for c in CATALOGUE + [SHEET_WRONG]])
def test_concealed_effect_is_named(results, case):
    d, seconds = results[case[0]]
    v = d["verdict"]
    assert v["effect"] == case[6], json.dumps(v, indent=1, default=str)
    if v["effect"] not in ("none", "unexplained"):
        assert v["rms_after"] < 0.7 * v["rms_before"]  # the fit improves, on the same residuals
        cand = next(c for c in d["candidates"] if c["effect"] == v["effect"])
        assert cand["cv_gain"] > 0.05  # and on data it was not fitted on


def test_fitted_parameters_are_close_to_the_concealed_ones(results):
    d, _ = results["restitution falls 0.3 per m/s"]
    p = next(c for c in d["candidates"] if c["effect"] == "restitution_velocity")["params"]
    assert p["chi0"] == pytest.approx(0.75, abs=0.03) and p["chi1 (per m/s)"] == pytest.approx(0.3, rel=0.2)
    d, _ = results["guide drag mu 0.3"]
    assert d["candidates"][0]["params"]["mu"] == pytest.approx(0.3, rel=0.2)
    d, _ = results[SHEET_WRONG[0]]
    p = next(c for c in d["candidates"] if c["effect"] == "clearance_asymmetry")["params"]
    assert p["clearance_m"] == pytest.approx(0.024, rel=0.03)
    d, _ = results["clean, damper"]
    # the sheet's clearance is the true one: every q of the clearance scan is scored on the same impacts
    # with the same errors, so none gains by trimming or by inflating them (it drifted to the scan's edge)
    p = next(c for c in d["candidates"] if c["effect"] == "clearance_asymmetry")["params"]
    assert p["clearance_over_sheet"] == pytest.approx(1.0, abs=0.03)
    assert d["baseline"]["params"]["chi"] == pytest.approx(0.75, abs=0.02)
    assert d["baseline"]["params"]["rm"] == pytest.approx(0.1, rel=0.05)


def test_cli_writes_json_and_plots(tmp_path):
    t, X = simulate(STICK_PAPER, effect="stick_slip", magnitude=0.1, noise=1e-5)
    csv = write(tmp_path, "stick", t, X, STICK_PAPER)
    out = tmp_path / "d.json"
    assert main(["diagnose", str(csv), f"--json={out}", "--plots", str(tmp_path / "plots")]) == 0
    d = json.loads(out.read_text())
    assert d["verdict"]["effect"] == "stick_slip"
    assert {"verdict", "baseline", "candidates", "mismatch"} <= set(d)
    for png in ("recording.png", "residual.png", "where.png"):
        assert (tmp_path / "plots" / png).stat().st_size > 5000


DATA = stickslip_data()


@pytest.mark.parametrize("stem,expected", [("k168Nm_v42", {"stick_slip"}),
                                           # with the noise model of runtime/signal.py, track_friction explains
                                           # about half of the excess misfit (under the 70 % asked): the closest
                                           ("k168Nm_v4300", {"unexplained"}),
                                           ("k1002Nm_v4300", {"none", "unexplained"})])
def test_real_recordings(tmp_path, stem, expected):
    from impactdamper.runtime.convert import colas2019

    csv, _ = colas2019(DATA / f"{stem}.mat", tmp_path)
    t0 = time.time()
    d = diagnose(load_recording(csv))
    assert time.time() - t0 < 120
    assert d["verdict"]["effect"] in expected, d["verdict"]
    if stem == "k168Nm_v4300":  # the track's friction profile is the candidate that comes closest
        applicable = [c for c in d["candidates"] if c["applicable"]]
        assert max(applicable, key=lambda c: c["explained"])["effect"] == "track_friction"
    if d["verdict"]["effect"] == "stick_slip":
        assert d["verdict"]["rms_after"] < 0.6 * d["verdict"]["rms_before"]
    if stem == "k168Nm_v42":  # the belt speed is fitted from the stick phases, the file name says 42 um/s
        p = next(c for c in d["candidates"] if c["effect"] == "stick_slip")["params"]
        assert p["belt_speed_m_per_s"] == pytest.approx(42e-6, rel=0.1)
        assert "stick_slip" not in d["detection_limits"]  # named by its stick phases, not by a strength


def _documented_keys():
    """The keys docs/diagnose-output.md lists without a condition ("- `a.b`: ..." items), as
    (section, key): section "candidates" for the keys of each candidate entry, else "" (the top level)."""
    import re

    text = (Path(__file__).resolve().parent.parent / "docs" / "diagnose-output.md").read_text()
    keys, section = [], ""
    for line in text.splitlines():
        if line.startswith("## "):
            section = "candidates" if "candidates" in line else ""
        m = re.match(r"- `([a-z_.]+)`(?:, `([a-z_.]+)`)?(?:, `([a-z_.]+)`)?( \(when| \(on an)?", line)
        if m and not m.group(4):
            keys += [(section, k) for k in m.groups()[:3] if k]
    return keys


def test_the_documented_output_keys_are_in_the_output(results):
    d, _ = results["clean, damper"]
    keys = _documented_keys()
    assert {("", "baseline.noise"), ("", "baseline.impacts_between_others"), ("candidates", "applicable")} <= set(keys)
    for section, key in keys:
        for node in (d["candidates"] if section else [d]):
            for part in key.split("."):
                assert isinstance(node, dict) and part in node, key
                node = node[part]


# the named effect's model, simulated (runtime/effect_simulation.py), against the baseline's simulation: on
# recordings from the test-only simulator, whose force laws differ from the candidates' (a restitution law,
# Coulomb-viscous drag, a wall-to-wall travel off the sheet, a cubic spring about the unstretched length)
@pytest.mark.parametrize("name", ["guide drag mu 0.3",
                                  "restitution falls 0.3 per m/s", "cubic spring 0.05, damper",
                                  pytest.param(SHEET_WRONG[0], marks=pytest.mark.xfail(strict=True, reason=(
                                      "the baseline's rm and chi, fitted with the sheet's short clearance, absorb it "
                                      "in the long-run statistics: its simulation's cycle amplitude is 14.82 mm, the "
                                      "recording's 14.84, the true clearance's 13.45")))])
def test_the_named_effects_simulation_is_closer_to_the_recording(results, name):
    d, _ = results[name]
    sc = d["simulation_check"]
    assert sc["status"] == "ok" and sc["augmented_is_verdict"], sc.get("summary")
    a, b = sc["augmented"], sc["baseline"]
    assert a["model"] == d["verdict"]["effect"] and a["status"] == "ok"
    assert a["distance_to_recording"] < b["distance_to_recording"], sc["summary"]


def test_a_contradicted_effect_is_not_named_and_the_verdict_is_decided_again(tmp_path, monkeypatch):
    # the wiring of runtime/diagnose.py: when the named effect's simulation contradicts it, the candidate is
    # set aside with a note and the verdict decided without it (here the drag case of the catalogue)
    from impactdamper.runtime import simulation_check

    calls = []
    monkeypatch.setattr(simulation_check, "contradicts", lambda sim: not calls.append(1) and len(calls) == 1)
    monkeypatch.setattr(simulation_check, "contradiction", lambda sim: "simulated as fitted, it loses the motion")
    case = next(c for c in CATALOGUE if c[0] == "guide drag mu 0.3")
    d, _ = _run(tmp_path, case)
    drag = next(c for c in d["candidates"] if c["effect"] == "secondary_friction")
    assert d["verdict"]["effect"] != "secondary_friction" and not drag["accepted"]
    assert drag["note"].startswith("not named: simulated as fitted")
