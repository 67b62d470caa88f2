"""Closing the loop (runtime/simulation_check.py), the held-out one-period prediction error
(runtime/heldout.py) and the track_friction effect, on test-only recordings (tests/track_synthetic.py:
solve_ivp, a tanh + cubic friction law, a multiplicative friction profile along the track) and on the
real sliding recordings (Colas et al. 2019, CeCILL-B)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from impactdamper.runtime import heldout, simulation_check as sc
from impactdamper.runtime.analytic import limit_cycle
from impactdamper.runtime.params import Params
from impactdamper.runtime.paths import stickslip_data
from impactdamper.runtime.recording import load_recording

import track_synthetic as ts

SEED_RMS = np.random.default_rng(2026).uniform(0.05, 0.15, 2)  # profile strengths drawn at random


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    d = tmp_path_factory.mktemp("track")
    recs = {"clean": load_recording(*ts.record(str(d / "clean"), 0.0, 11))}
    for i, rms in enumerate(SEED_RMS):
        recs[f"profile{i}"] = load_recording(*ts.record(str(d / f"profile{i}"), float(rms), 20 + i))
    return recs


def test_baseline_simulation_reaches_the_averaged_limit_cycle():
    # eq. (11): A1 = 2 sqrt(-alpha / (3 gamma)) for small alpha, gamma (beta = 0: no mean shift)
    p = Params(alpha=-0.02, beta=0.0, gamma=0.01)
    A1 = limit_cycle(p)["A1"]
    n = int(300 * 64)
    u, status = sc.simulate_baseline(0.2, 0.0, n, 2 * math.pi / 64, p.alpha, p.beta, p.gamma)
    assert status == "ok"
    assert 0.5 * np.ptp(u[-64 * 20:]) == pytest.approx(A1, rel=0.01)


def test_track_simulator_with_a_flat_profile_is_the_baseline():
    # two integrators (fixed-step RK4 with the generated track kernel, adaptive DP5(4)) of one model
    a, b, g = -0.1, -0.02, 0.3
    n, dtau = 64 * 10, 2 * math.pi / 64
    ub, _ = sc.simulate_baseline(0.5, 0.1, n, dtau, a, b, g)
    ut = sc.simulate_track(0.5, 0.1, n, dtau, a, b, g, 2.0, np.array([-1e3, 1e3]), np.zeros(2), 4)
    assert np.max(np.abs(ub - ut)) < 1e-6


def test_a_constant_level_shift_moves_only_the_mean():
    # delta(s) = 0.1 everywhere: equilibrium u = 0.1, the same cycle about it
    a, b, g = -0.1, 0.0, 0.3
    n, dtau = 64 * 200, 2 * math.pi / 64
    ut = sc.simulate_track(0.6, 0.0, n, dtau, a, b, g, 2.0, np.array([-1e5, 1e5]), np.full(2, 0.1), 4)
    tail = ut[-64 * 20:]
    A1 = 2 * math.sqrt(-a / (3 * g))
    assert 0.5 * (tail.max() + tail.min()) == pytest.approx(0.1, abs=0.01)
    assert 0.5 * np.ptp(tail) == pytest.approx(A1, rel=0.02)


def test_heldout_error_finds_a_friction_profile_along_the_track(synthetic):
    for key in ("profile0", "profile1"):
        res = heldout.compare(synthetic[key], ("baseline", "track_friction"))["track_friction"]
        assert res["first_to_second_gain"] >= 0.25 and res["second_to_first_gain"] >= 0.25, (key, res)


def test_heldout_error_does_not_reward_the_profile_on_a_uniform_track(synthetic):
    res = heldout.compare(synthetic["clean"], ("baseline", "track_friction"))["track_friction"]
    assert res["first_to_second_gain"] < 0.05 and res["second_to_first_gain"] < 0.05, res


def test_simulation_with_the_profile_matches_the_amplitude_better(synthetic, tmp_path):
    for key in ("profile0", "profile1"):
        out = sc.run(synthetic[key])
        r, b, a = (out[k]["amplitude_m"] for k in ("recording", "baseline", "augmented"))
        assert abs(a - r) < 0.5 * abs(b - r), (key, r, b, a)
        assert out["augmented"]["frequency_Hz"] == pytest.approx(ts.OMEGA / (2 * math.pi), rel=0.05)
    sc.figure(tmp_path / "check.pdf", out)
    sc.figure(tmp_path / "check.png", out)
    assert (tmp_path / "check.pdf").stat().st_size > 5000 and (tmp_path / "check.png").stat().st_size > 5000


def test_effective_mass_on_a_rig_that_matches_its_sheet(synthetic):
    sig = heldout.signal(synthetic["clean"])
    em = heldout.effective_mass(sig, ts.MASS * ts.OMEGA**2, ts.MASS)
    assert em["ratio_to_sheet"] == pytest.approx(1.0, abs=0.03)


# --- the real sliding recordings -----------------------------------------------------------------
DATA = stickslip_data()
real = pytest.mark.skipif(DATA is None, reason="the Colas et al. 2019 recordings are not present (set "
                          "IMPACTDAMPER_DATA to the folder holding k168Nm_v4300.mat ...)")
SLIDING = ["k168Nm_v4300", "k1002Nm_v4300", "k168Nm_v1100"]


def _real(tmp_path, stem):
    from impactdamper.runtime.convert import colas2019

    csv, js = colas2019(DATA / f"{stem}.mat", tmp_path)
    return load_recording(csv, js)


@real
@pytest.mark.parametrize("stem", SLIDING)
def test_real_track_friction_beats_the_baseline_held_out_both_ways(tmp_path, stem):
    res = heldout.compare(_real(tmp_path, stem), ("baseline", "track_friction"))["track_friction"]
    assert res["first_to_second_gain"] >= 0.25 and res["second_to_first_gain"] >= 0.25, res


@real
@pytest.mark.parametrize("stem", SLIDING[:2] + [pytest.param(SLIDING[2], marks=pytest.mark.xfail(
    strict=True, reason="known miss: on k168Nm_v1100 (irregular slips, 58 % stuck) the model fitted with the "
    "profile has gamma < 0 and its simulation runs away"))])
def test_real_simulation_with_the_profile_matches_the_amplitude_better(tmp_path, stem):
    out = sc.run(_real(tmp_path, stem))  # baseline: identify's weak-form fit
    r, b, a = (out[k]["amplitude_m"] for k in ("recording", "baseline", "augmented"))
    assert abs(a - r) < abs(b - r), (r, b, a)


@real
@pytest.mark.parametrize("stem,lo,hi", [("k168Nm_v4300", 0.5, 0.75), ("k1002Nm_v4300", 0.5, 0.75)])
def test_real_effective_mass_is_below_the_sheet(tmp_path, stem, lo, hi):
    rec = _real(tmp_path, stem)
    em = heldout.effective_mass(heldout.signal(rec), rec.rig.spring_stiffness_N_per_m, rec.rig.primary_mass_kg)
    assert lo < em["ratio_to_sheet"] < hi and em["ratio_sigma"] < 0.05, em


@real
def test_real_diagnose_closes_the_loop_with_track_friction(tmp_path):
    # the verdict on this recording is tests/test_diagnose.py's; here: the augmented simulation runs
    # (track_friction applicable) and matches the measured amplitude better than the baseline's
    from impactdamper.runtime.diagnose import diagnose

    d = diagnose(_real(tmp_path, "k168Nm_v4300"), plots_dir=tmp_path / "plots")
    sc_ = d["simulation_check"]
    r, b, a = (sc_[k]["amplitude_m"] for k in ("recording", "baseline", "augmented"))
    assert abs(a - r) < abs(b - r)
    assert "baseline simulation" in sc_["summary"] and (tmp_path / "plots" / "simulation_check.png").exists()


@real
def test_real_identify_prints_the_simulated_amplitude(tmp_path, capsys):
    from impactdamper.cli.main import main
    from impactdamper.runtime.convert import colas2019

    csv, js = colas2019(DATA / "k168Nm_v4300.mat", tmp_path)
    assert main(["identify", str(csv), "--rig", str(js)]) == 0
    out = capsys.readouterr().out
    # the identified model simulated beside the recording (runtime/chain.py), and the effective mass
    assert "simulated" in out and "measured" in out and "effective mass k/omega^2" in out


def test_damper_baseline_simulation_reproduces_a_clean_recording(tmp_path):
    # a clean recording of the catalogue's other rig with a damper (its own simulator): the calibrated
    # baseline, simulated by the event-driven simulator, gives the recording's amplitude, frequency
    # and impacts per cycle (on the paper rig the motion is irregular and 4 s of it differ by ~15 %)
    from diagnose_catalogue import OTHER, simulate, write
    from impactdamper.runtime.diagnose import diagnose

    damper = dict(m=0.036, d=0.0096, chi=0.8)
    t, X = simulate(OTHER, damper=damper, noise=3e-6, seed=5)
    d = diagnose(load_recording(write(tmp_path, "rec", t, X, OTHER, damper)))
    s = d["simulation_check"]
    assert s["status"] == "ok" and s["baseline"]["status"] == "ok"
    r, b = s["recording"], s["baseline"]
    assert b["amplitude_m"] == pytest.approx(r["amplitude_m"], rel=0.05)
    assert b["frequency_Hz"] == pytest.approx(r["frequency_Hz"], rel=0.02)
    assert b["impacts_per_cycle"] == pytest.approx(r["impacts_per_cycle"], rel=0.1)


def test_diagnose_names_track_friction_on_a_varying_track_and_none_on_a_uniform_one(synthetic, tmp_path, capsys):
    from impactdamper.cli.main import main
    from impactdamper.runtime.diagnose import diagnose

    assert diagnose(synthetic["clean"])["verdict"]["effect"] == "none"
    for key in ("profile0", "profile1"):
        d = diagnose(synthetic[key])
        assert d["verdict"]["effect"] == "track_friction", (key, d["verdict"])
        s = d["simulation_check"]
        assert s["status"] == "ok" and s["augmented_is_verdict"]
    rec = synthetic["profile0"]
    assert main(["diagnose", str(rec.path), "--plots", str(tmp_path / "p")]) == 0
    assert (tmp_path / "p" / "simulation_check.png").exists()
    out = capsys.readouterr().out
    assert "verdict: track_friction" in out and "simulation check: amplitude: baseline simulation" in out


def test_mass_across_impacts_is_no_finding_about_the_rig():
    # 17 % over the sheet, fitted across a damper's impacts: the impacts' momentum, not the rig's mass
    em = {"effective_mass_kg": 0.658, "effective_mass_sigma_kg": 0.0019, "ratio_to_sheet": 1.174, "ratio_sigma": 0.003}
    assert "a finding about the rig:" in sc.mass_line(em)
    assert "not a finding about the rig" in sc.mass_line(dict(em, across_impacts=True))


def test_a_simulation_at_rest_has_no_frequency_in_the_summary():
    """A baseline fitted with friction that damps (alpha > 0, e.g. across stick phases) comes to rest: its
    summary says so rather than printing 'nan'."""
    from impactdamper.runtime.simulation_check import summary

    rest = {"amplitude_m": 0.0, "steady_amplitude_m": 0.0, "cycle_amplitude_m": 0.0, "frequency_Hz": float("nan")}
    rec = {"amplitude_m": 1.76e-4, "cycle_amplitude_m": 5.3e-6, "frequency_Hz": 9.59}
    text = summary({"baseline": rest, "recording": rec})
    assert "frequency none (at rest) / 9.59 Hz" in text and "nan" not in text


def test_a_simulation_that_loses_the_motion_contradicts_the_verdict():
    def sim(da, db, status="ok"):
        return {"augmented": {"distance_to_recording": da, "status": status, "cycle_amplitude_m": 1e-6},
                "baseline": {"distance_to_recording": db}, "recording": {"cycle_amplitude_m": 0.02}}

    assert sc.contradicts(sim(7.0, 0.05))  # bc3583-like: a fitted friction law that quenches the oscillation
    assert not sc.contradicts(sim(1.24, 0.41))  # the tune halves' worst right name (a guide's drag): 3 x
    assert not sc.contradicts(sim(0.3, 0.01))  # both within the statistics' scatter of the floor
    assert not sc.contradicts(sim(7.0, 0.05, status="chatter: stopped"))  # nothing to compare
    assert not sc.contradicts({"baseline": {"distance_to_recording": 0.1}})
    assert "loses the recording's motion" in sc.contradiction(sim(7.0, 0.05))


def test_a_named_effect_whose_simulation_blows_up_contradicts_it():
    # the kernel can finish a run whose state went to NaN (a fitted law extrapolated past the velocities it
    # was fitted on): its samples, not its status, say so, and a model that blows up where the baseline's
    # simulation runs has lost the recording's motion
    t = np.arange(4000) * 1e-3
    x = np.full_like(t, np.nan)
    x[:1000] = np.sin(2 * math.pi * 5 * t[:1000])
    m = sc.measures(t, x, 2 * math.pi * 5)
    assert m["status"] == "diverged"
    assert sc._run_status(m, "ok") == sc.DIVERGED
    assert sc._run_status(m, "chatter") == "chatter"  # a stopped run keeps its own status
    ok = sc.measures(t, np.sin(2 * math.pi * 5 * t), 2 * math.pi * 5)
    assert sc._run_status(ok, "ok") == "ok"
    sim = {"baseline": {"status": "ok", "distance_to_recording": 0.02},
           "augmented": {"status": sc.DIVERGED}}
    assert sc.contradicts(sim) and "diverges" in sc.contradiction(sim)
    sim["baseline"]["status"] = sc.DIVERGED  # nothing to compare against
    assert not sc.contradicts(sim)


def test_a_clean_recording_whose_named_law_blows_up_in_simulation_is_none(tmp_path):
    # the spent held-out half 5419-5543's clean displacement bc5419 (0.1 %, every impact seen): a friction law
    # beyond the cubic gained 21 % (26 % held out) by the mostly-seen rule, but simulated as fitted it
    # diverges (runtime/simulation_check._run_status), which sets it aside: the verdict is decided again. Since
    # the free-flight noise is measured with the sheet's friction prior (baseline._free_flight_sigma) the law
    # may not pass the naming rules at all; then it must not be accepted
    from impactdamper.runtime.diagnose import diagnose
    from impactdamper.runtime.recording import load_recording

    from blind_catalogue import write_for_test

    csv, rig, _, truth, _ = write_for_test(tmp_path, 5419)
    assert truth["label"] == "none" and truth["sensor"] == "displacement"
    out = diagnose(load_recording(csv, rig))
    assert out["verdict"]["effect"] == "none"
    law = next(c for c in out["candidates"] if c["effect"] == "friction_higher_order")
    if "diverges" not in law.get("note", ""):
        assert not law["accepted"], law.get("note")
