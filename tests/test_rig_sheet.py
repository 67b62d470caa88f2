"""A rig sheet on every computing command (issue 12, item 2): SI in, SI out beside the non-dimensional values,
each value labelled with where it came from; identify -> --write-rig -> simulate --rig as one chain.

Expected SI values are computed here from the definitions (x0 the length unit, omega = sqrt(k/M) the time unit),
and the chain is checked against a recording of tests/synthetic.py (solve_ivp, its own SI model)."""
import csv
import json
import math

import numpy as np
import pytest
from synthetic import simulate_recording, write

from impactdamper.cli.main import main

PAPER_SHEET = {"primary_mass_kg": 0.56, "spring_stiffness_N_per_m": 763.0, "static_offset_m": 0.010,
               "secondary_mass_kg": 0.0448, "clearance_m": 0.032, "restitution": 0.8,
               "friction": {"alpha": -0.04, "beta": -0.0099, "gamma": 0.0088}}
F_PAPER = math.sqrt(763.0 / 0.56) / (2 * math.pi)  # Hz


def run(argv, capsys):
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def _sheet(tmp_path, name="rig.json", **changes):
    d = dict(PAPER_SHEET, **changes)
    d = {k: v for k, v in d.items() if v is not None}
    (tmp_path / name).write_text(json.dumps(d))
    return str(tmp_path / name)


def test_solve_from_the_sheet_equals_solve_from_options_with_si(tmp_path, capsys):
    code, out, _ = run(["solve", "--d0", "1.6", "--rm", "0.08", "--chi", "0.8", "--json"], capsys)
    plain = json.loads(out)
    code, out, _ = run(["solve", "--rig", _sheet(tmp_path), "--json"], capsys)
    assert code == 0
    d = json.loads(out)
    # rm = m/M = 0.0448/0.56, d0 = d/(2 x0) = 0.032/0.02, chi = 0.8
    for k in ("a", "Omega", "tau1"):
        assert d[k] == pytest.approx(plain[k], rel=1e-9)
    si = d["si"]
    assert si["amplitude_mm"] == pytest.approx(d["a"] * 10.0, rel=1e-12)
    assert si["frequency_Hz"] == pytest.approx(d["Omega"] * F_PAPER, rel=1e-12)
    assert si["impacts_per_s"] == pytest.approx(2 * d["Omega"] * F_PAPER, rel=1e-12)
    v_unit = 0.010 * math.sqrt(763.0 / 0.56)
    assert si["impulse_per_impact_N_s"] == pytest.approx(0.0448 * (d["v2"] - d["v1"]) * v_unit, rel=1e-9)
    par = d["rig_setup"]["parameters"]
    assert {par[k]["origin"] for k in par} == {"from the rig sheet"}


def test_options_override_the_sheet_and_say_so(tmp_path, capsys):
    code, out, _ = run(["solve", "--rig", _sheet(tmp_path), "--chi", "0.7"], capsys)
    assert code == 0
    assert "chi = 0.7 (from the command line)" in out and "rm = 0.08 (from the rig sheet)" in out
    assert "in SI: amplitude" in out


def test_limit_cycle_names_its_rig(tmp_path, capsys):
    code, out, _ = run(["limit-cycle", "--alpha", "-0.1914", "--beta", "-14.96", "--gamma", "112.2", "--json"], capsys)
    d = json.loads(out)
    assert code == 0 and "si" not in d and "non-dimensional results only" in d["rig_setup"]["rig"]
    code, out, _ = run(["limit-cycle", "--alpha", "-0.1914", "--beta", "-14.96", "--gamma", "112.2"], capsys)
    assert "paper" not in out and "Hz" not in out and "mm" not in out
    code, out, _ = run(["limit-cycle"], capsys)
    assert "the paper's rig" in out and "24.618 mm" in out  # A1 = 2 sqrt(0.04 / (3 * 0.0088)) x 10 mm
    rig = _sheet(tmp_path, primary_mass_kg=0.0186, spring_stiffness_N_per_m=168.0, static_offset_m=0.00093,
                 friction={"alpha": -0.1914, "beta": -14.96, "gamma": 112.2}, secondary_mass_kg=None,
                 clearance_m=None, restitution=None)
    code, out, _ = run(["limit-cycle", "--rig", rig, "--json"], capsys)
    d = json.loads(out)
    A1 = 2 * math.sqrt(0.1914 / (3 * 112.2))
    assert d["A1"] == pytest.approx(A1, rel=1e-9)
    assert d["si"]["A1_mm"] == pytest.approx(A1 * 0.93, rel=1e-9)
    assert d["si"]["frequency_Hz"] == pytest.approx(math.sqrt(168.0 / 0.0186) / (2 * math.pi), rel=1e-12)


def test_sheet_without_x0_or_damper_is_an_input_error(tmp_path, capsys):
    code, _, err = run(["solve", "--rig", _sheet(tmp_path, static_offset_m=None)], capsys)
    assert code == 2 and "static_offset_m" in err and err.count("\n") == 1
    nodamp = _sheet(tmp_path, secondary_mass_kg=None, clearance_m=None, restitution=None)
    code, _, err = run(["solve", "--rig", nodamp, "--d0", "1"], capsys)
    assert code == 3 or code == 0  # rm = 0 from the sheet: solved or no two-impact motion, not a usage error
    code, _, err = run(["solve", "--d0", "1", "--chi", "0.8"], capsys)
    assert code == 2 and "--rm is required" in err


def test_simulate_without_damper_on_the_sheet(tmp_path, capsys):
    nodamp = _sheet(tmp_path, secondary_mass_kg=None, clearance_m=None, restitution=None)
    code, out, _ = run(["simulate", "--rig", nodamp, "--periods", "200", "--json"], capsys)
    d = json.loads(out)
    assert code == 0 and d["impacts_per_cycle"] == 0 and d["si"]["impacts_per_s"] == 0
    assert d["rig_setup"]["parameters"]["d0"]["origin"].startswith("unused")
    # the uncontrolled cycle of eq. (11): peak-to-peak 2 A1 x0 = 49.2 mm at about the natural frequency
    assert d["si"]["peak_to_peak_mm"] == pytest.approx(2 * 2 * math.sqrt(0.04 / 0.0264) * 10, rel=0.01)
    assert d["si"]["frequency_Hz"] == pytest.approx(F_PAPER, rel=0.01)


def test_sweep_with_a_rig_has_si_columns(tmp_path, capsys):
    out = tmp_path / "s.csv"
    code, _, err = run(["sweep", "--method", "analytic", "--rig", _sheet(tmp_path), "--d0", "1.2,1.6",
                        "--out", str(out), "--quiet"], capsys)
    assert code == 0, err
    rows = list(csv.DictReader(out.open()))
    assert [float(r["d0_nondim"]) for r in rows] == [1.2, 1.6]
    assert [float(r["rm_nondim"]) for r in rows] == pytest.approx([0.08, 0.08])
    assert [float(r["chi_nondim"]) for r in rows] == [0.8, 0.8]
    for r in rows:
        assert float(r["clearance_d_mm"]) == pytest.approx(2 * float(r["d0_nondim"]) * 10.0)
        assert float(r["frequency_Hz"]) == pytest.approx(float(r["Omega_nondim"]) * F_PAPER, rel=1e-9)


# --- identify -> rig sheet -> simulate --rig ----------------------------------------------------------------------
RIG = dict(M=0.30, k=400.0, x0=0.005, V0=0.05, alpha=-0.06, beta=0.012, gamma=0.02)


@pytest.fixture(scope="module")
def chain(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("chain")
    # started near the cycle (A1 = 2 sqrt(-alpha / (3 gamma)) = 2 x0), so the recording is mostly steady state
    t, X = simulate_recording(16, 2000, rig=RIG, X_start=RIG["x0"] * 3.0, noise=1e-5, spikes=6, seed=3)
    clean_t, clean_X = simulate_recording(16, 2000, rig=RIG, X_start=RIG["x0"] * 3.0, noise=0.0, spikes=0, seed=3)
    csv_path = write(tmp, "rec", t, X, {"primary_mass_kg": 0.36, "spring_stiffness_N_per_m": 400.0})  # M off by 20 %
    fit_path, rig_path = tmp / "fit.json", tmp / "fitted_rig.json"
    assert main(["identify", str(csv_path), "--write-rig", str(rig_path), f"--json={fit_path}"]) == 0
    sim_path = tmp / "sim.json"
    assert main(["simulate", "--rig", str(rig_path), f"--json={sim_path}"]) == 0
    return (json.loads(fit_path.read_text()), json.loads(rig_path.read_text()), json.loads(sim_path.read_text()),
            clean_t, clean_X)


def test_written_sheet_carries_the_fit(chain):
    fit, sheet, sim, *_ = chain
    assert sheet["friction"] == {"alpha": fit["alpha"], "beta": fit["beta"], "gamma": fit["gamma"]}
    assert sheet["static_offset_m"] == fit["x0_m"]
    assert sheet["primary_mass_kg"] == pytest.approx(400.0 / fit["omega_rad_per_s"] ** 2, rel=1e-12)
    assert sheet["primary_mass_kg"] == pytest.approx(RIG["M"], rel=0.01)  # the true mass, not the sheet's 0.36
    assert set(sheet["fitted"]["keys"]) == {"friction", "static_offset_m", "primary_mass_kg"}
    assert sheet["fitted"]["sheet_primary_mass_kg"] == 0.36
    assert sim["rig_setup"]["parameters"]["alpha"]["origin"] == "fitted"


def test_simulated_matches_the_recording(chain):
    """The identified model simulated on its rig moves like the recording: amplitude and frequency of the clean
    synthetic motion (half peak-to-peak and zero crossings over its last quarter, computed here)."""
    fit, sheet, sim, t, X = chain
    tail = slice(3 * len(t) // 4, None)
    x = X[tail] - np.mean(X[tail])
    amp = 0.5 * np.ptp(x)
    up = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
    freq = (len(up) - 1) / (t[tail][up[-1]] - t[tail][up[0]])
    assert sim["si"]["amplitude_mm"] * 1e-3 == pytest.approx(amp, rel=0.03)
    assert sim["si"]["frequency_Hz"] == pytest.approx(freq, rel=0.01)
    c = fit["model_vs_recording"]
    assert c["measured"]["amplitude_m"] == pytest.approx(amp, rel=0.03)
    assert c["measured"]["frequency_Hz"] == pytest.approx(freq, rel=0.02)
    assert c["simulated"]["frequency_Hz"] == pytest.approx(sim["si"]["frequency_Hz"], rel=1e-9)


def test_attractors_and_continuation_in_si(tmp_path, capsys):
    code, out, _ = run(["simulate", "--rig", _sheet(tmp_path), "--starts", "2", "--periods", "50", "--json"], capsys)
    d = json.loads(out)
    assert code == 0
    for g in d["attractors"]:
        assert g["si"]["frequency_Hz"] == pytest.approx(g["Omega"] * F_PAPER, rel=1e-12)
        assert g["si"]["amplitude_mm"] == pytest.approx(g["amplitude"] * 10.0, rel=1e-12)
    code, out, _ = run(["orbit", "--rig", _sheet(tmp_path), "--continue", "1.5:1.6:0.1", "--json"], capsys)
    d = json.loads(out)
    assert code == 0 and len(d["orbits"]) == 2
    for o in d["orbits"]:
        if o["converged"]:
            assert o["si"]["frequency_Hz"] == pytest.approx(o["Omega"] * F_PAPER, rel=1e-12)


def test_simulate_reports_the_hardest_impact_in_si(capsys):
    """The closing speed of the hardest impact in the measured window, in m/s = (x0 omega units) x x0 omega;
    of the order of the primary's speed amplitude; without a damper there is none."""
    code, out, err = run(["simulate", "--d0", "1.6", "--rm", "0.08", "--chi", "0.8", "--periods", "120",
                          "--lyapunov-periods", "0", "--json"], capsys)
    assert code == 0, err
    d = json.loads(out)
    v = d["impact_speed_max"]
    assert d["si"]["impact_speed_max_m_per_s"] == pytest.approx(v * 0.010 * math.sqrt(763 / 0.56), rel=1e-12)
    # a sanity bound, not a law: the primary's speed amplitude is about amplitude x Omega (Omega near 1), and
    # the secondary, thrown by the walls, moves at speeds of that order
    assert 0.3 * d["amplitude"] < v < 3 * d["amplitude"]
    code, out, err = run(["simulate", "--d0", "1.6", "--rm", "0", "--chi", "0.8", "--periods", "60",
                          "--lyapunov-periods", "0", "--json"], capsys)
    assert "impact_speed_max_m_per_s" not in json.loads(out)["si"]


@pytest.mark.parametrize("bad", [-1, 0, "abc", True])
def test_friction_tolerance_must_be_a_positive_number(tmp_path, bad):
    from impactdamper.runtime.params import InputError
    from impactdamper.runtime.recording import load_rig

    with pytest.raises(InputError, match="friction_tolerance"):
        load_rig(_sheet(tmp_path, friction_tolerance=bad))
    sheet, warnings = load_rig(_sheet(tmp_path, friction_tolerance=0.05))
    assert sheet.friction_tolerance == 0.05 and not warnings
    assert load_rig(_sheet(tmp_path, friction=None))[0].friction_tolerance == 0.1  # the default
    _, warnings = load_rig(_sheet(tmp_path, friction=None, friction_tolerance=0.05))
    assert any("friction_tolerance ignored" in w for w in warnings)


def test_the_sheets_si_lines_show_what_the_command_line_replaced(tmp_path, capsys):
    """--rm and --d0 replace the sheet's secondary mass and clearance: the SI lines give the values used
    (rm M, 2 d0 x0) and the sheet's beside them, in the text and in --json's rig_setup.sheet."""
    code, out, _ = run(["solve", "--rig", _sheet(tmp_path), "--rm", "0.2", "--d0", "0.8", "--json"], capsys)
    assert code == 0
    sheet = json.loads(out)["rig_setup"]["sheet"]
    assert sheet["secondary_mass_kg"]["value"] == pytest.approx(0.2 * 0.56, rel=1e-12)
    assert sheet["clearance_m"]["value"] == pytest.approx(2 * 0.8 * 0.010, rel=1e-12)
    assert sheet["secondary_mass_kg"]["origin"] == "from the command line (--rm); the rig sheet's 0.0448"
    assert sheet["restitution"]["origin"] == "from the rig sheet"
    code, out, _ = run(["solve", "--rig", _sheet(tmp_path), "--rm", "0.2"], capsys)
    assert "secondary_mass_kg = 0.112 (from the command line (--rm); the rig sheet's 0.0448)" in out


@pytest.mark.parametrize("changes, warned", [({"clearance_m": 32.0}, "clearance_m = 32 m"),
                                             ({"static_offset_m": 10.0}, "static_offset_m = 10 m"),
                                             ({"clearance_m": 0.3, "static_offset_m": 0.001}, "300 x the static offset"),
                                             ({}, None)])
def test_sheet_lengths_that_look_like_millimetres_are_warned_about(tmp_path, capsys, changes, warned):
    """A clearance of 32 'm' (32 mm meant) ran with no word, d0 = 1600 and no impact: lengths above
    0.5 m, or a clearance of more than 100 static offsets, are warned about, on stderr and in --json."""
    from impactdamper.runtime.recording import load_rig

    _, warnings = load_rig(_sheet(tmp_path, **changes))
    words = [w for w in warnings if "millimetres labelled as metres" in w]
    assert (warned is None and not words) or (len(words) == 1 and warned in words[0]), warnings
    if warned is not None and "clearance" in changes and "static_offset_m" not in changes:
        code, out, err = run(["solve", "--rig", _sheet(tmp_path, **changes), "--json"], capsys)
        assert "millimetres labelled as metres" in err
        assert any("millimetres" in w for w in json.loads(out)["warnings"])
