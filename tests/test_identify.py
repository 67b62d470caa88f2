"""identify: known coefficients recovered from recordings made by tests/synthetic.py (solve_ivp, SI, its own
friction curve), with noise, spikes and transients; the paper's method side by side; real-data conversion."""
import json
import math
from pathlib import Path

import numpy as np
import pytest
from synthetic import PAPER, simulate_recording, write

from impactdamper.runtime.identify import identify
from impactdamper.runtime.recording import load_recording

from impactdamper.runtime.paths import stickslip_data

DATA = stickslip_data()
OTHER_RIG = dict(M=0.30, k=400.0, x0=0.005, V0=0.05, alpha=-0.06, beta=0.012, gamma=0.02)


def _sheet(rig, with_x0):
    d = {"primary_mass_kg": rig["M"], "spring_stiffness_N_per_m": rig["k"]}
    if with_x0:
        d["static_offset_m"] = rig["x0"]
    return d


CASES = [
    # name, rig, fs, start (in x0 from equilibrium), noise (m), spikes, x0 on the sheet
    ("paper rig 256 Hz, growing from near rest", PAPER, 256, 0.05, 2e-5, 6, True),
    ("paper rig 2 kHz, decaying onto the cycle, x0 fitted", PAPER, 2000, 4.0, 2e-5, 10, False),
    ("other rig 2 kHz, beta > 0, x0 fitted", OTHER_RIG, 2000, 2.0, 1e-5, 10, False),
    ("other rig 256 Hz", OTHER_RIG, 256, 0.3, 1e-5, 4, True),
]


@pytest.mark.parametrize("name,rig,fs,start,noise,spikes,with_x0", CASES, ids=[c[0] for c in CASES])
def test_weak_form_recovers_known_coefficients(tmp_path, name, rig, fs, start, noise, spikes, with_x0):
    t, X = simulate_recording(16, fs, rig=rig, X_start=rig["x0"] * (1 + start), noise=noise, spikes=spikes, seed=fs)
    fit = identify(load_recording(write(tmp_path, "rec", t, X, _sheet(rig, with_x0))))
    assert fit["spikes_removed"] >= spikes
    assert fit["alpha"] == pytest.approx(rig["alpha"], rel=0.03)
    assert fit["beta"] == pytest.approx(rig["beta"], rel=0.05)
    assert fit["gamma"] == pytest.approx(rig["gamma"], rel=0.05)
    assert fit["x0_m"] == pytest.approx(rig["x0"], rel=0.01)
    assert fit["omega_rad_per_s"] == pytest.approx(math.sqrt(rig["k"] / rig["M"]), rel=1e-3)
    # the one-period prediction error is of the order of the noise, and better than the paper's method
    assert fit["methods"]["weak_form"]["fit_error"] < 0.05
    assert fit["methods"]["weak_form"]["fit_error"] < fit["methods"]["paper"]["fit_error"]


def test_paper_method_bias_is_the_backward_difference_lag(tmp_path):
    # Backward differences at step h estimate X'(t - h/2), X''(t - h): on a near-harmonic motion the lag
    # adds an apparent negative damping of about omega*h to alpha (independent of noise: none added here)
    t, X = simulate_recording(16, 2000, X_start=PAPER["x0"] * 3.4, noise=0.0, spikes=0)
    fit = identify(load_recording(write(tmp_path, "clean", t, X, _sheet(PAPER, True))))
    omega_h = math.sqrt(PAPER["k"] / PAPER["M"]) / 256.0
    assert fit["methods"]["paper"]["alpha"] - PAPER["alpha"] == pytest.approx(-omega_h, rel=0.05)
    assert fit["alpha"] == pytest.approx(PAPER["alpha"], rel=0.005)


def test_wrong_mass_on_the_rig_sheet_is_found(tmp_path):
    t, X = simulate_recording(16, 2000, X_start=PAPER["x0"] * 3, noise=1e-5)
    sheet = _sheet(PAPER, True) | {"primary_mass_kg": 0.45}  # the true mass is 0.56 kg
    fit = identify(load_recording(write(tmp_path, "wrongM", t, X, sheet)))
    assert fit["effective_mass_kg"] == pytest.approx(0.56, rel=0.005)
    assert any("M or k on the sheet" in w for w in fit["warnings"])
    assert fit["alpha"] == pytest.approx(PAPER["alpha"], rel=0.03)


def test_convert_colas2019_keeps_attribution_and_units(tmp_path):
    from impactdamper.runtime.convert import colas2019
    from scipy.io import loadmat

    csv, js = colas2019(DATA / "k168Nm_v4300.mat", tmp_path)
    rig = json.loads(js.read_text())
    assert rig["spring_stiffness_N_per_m"] == 168.0 and rig["belt_speed_m_per_s"] == pytest.approx(4.3e-3)
    assert "CeCILL-B" in rig["source"]["licence"] and "Colas" in rig["source"]["reference"]
    rec = load_recording(csv)
    raw = loadmat(DATA / "k168Nm_v4300.mat")
    # y = Fnorm m g / k
    np.testing.assert_allclose(rec.displacement, raw["Fnorm"].ravel() * 0.0307 * 9.81 / 168.0, rtol=1e-8)
    fit = identify(rec)
    assert fit["source"]["licence"].startswith("CeCILL-B")
    assert fit["methods"]["weak_form"]["fit_error"] < fit["methods"]["paper"]["fit_error"]


def test_acceleration_only_recording(tmp_path):
    # an accelerometer's signal: a = (F(V0 - X') - k X) / M from the synthetic motion, plus noise
    from synthetic import cubic_friction

    t, X = simulate_recording(16, 2000, X_start=PAPER["x0"] * 3, noise=0.0, spikes=0)
    V = np.gradient(X, t, edge_order=2)
    F = cubic_friction(**PAPER)
    a = (F(PAPER["V0"] - V) - PAPER["k"] * X) / PAPER["M"]
    a = a + 0.05 * np.random.default_rng(1).standard_normal(len(a))
    csv = tmp_path / "acc.csv"
    np.savetxt(csv, np.column_stack([t, a]), delimiter=",", header="time_s,acceleration_m_per_s2", comments="",
               fmt="%.10g")
    sheet = _sheet(PAPER, True)
    (tmp_path / "acc.json").write_text(json.dumps(sheet))
    fit = identify(load_recording(csv))
    assert fit["alpha"] == pytest.approx(PAPER["alpha"], rel=0.05)
    assert fit["gamma"] == pytest.approx(PAPER["gamma"], rel=0.05)
    # without x0 on the sheet the static offset is lost in the integration: a clear error
    from impactdamper.runtime.params import InputError

    (tmp_path / "acc.json").write_text(json.dumps(_sheet(PAPER, False)))
    with pytest.raises(InputError, match="static_offset_m"):
        identify(load_recording(csv))


def test_an_infinite_fit_error_says_why(tmp_path):
    """The paper's method on k168Nm_v4300 fits gamma < 0, whose one-period predictions diverge: the table's
    `inf` comes with a warning saying so (a newcomer's trial found it unexplained)."""
    from impactdamper.runtime.convert import colas2019

    csv, js = colas2019(DATA / "k168Nm_v4300.mat", tmp_path)
    fit = identify(load_recording(csv, js))
    paper = fit["methods"]["paper"]
    assert paper["gamma"] < 0 and not math.isfinite(paper["fit_error"])
    assert any("paper method's fit error is infinite" in w and "gamma" in w for w in fit["warnings"])
    assert not any("weak_form method's fit error" in w for w in fit["warnings"])
