"""The blind catalogue's simulator (tests/blind_sim.py) checked against independent physics, and its generator
(tests/blind_catalogue.py) checked for determinism and for keeping the truth off the rig sheet."""
import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import blind_catalogue as bc  # noqa: E402
from blind_sim import system_from_nondim, simulate  # noqa: E402

PAPER = dict(M=0.56, k=763.0, x0=0.010)


def _damper_run(t_end=3.0, **kw):
    s = system_from_nondim(**PAPER, v_belt=6.0, alpha=-0.04, beta=-0.0099, gamma=0.0088, rm=0.12, d0=1.1,
                           chi=0.7, **kw)
    y0 = [s.x0 * 3.2, 0.0, 0.3 * s.d, 0.0]
    return s, simulate(s, y0, t_end, np.linspace(0, t_end, 2001), raise_on_stick=True)


def test_impacts_conserve_momentum_and_lose_the_energy_restitution_says():
    s, r = _damper_run()
    assert len(r.impacts) > 20
    mu = s.M * s.m / (s.M + s.m)
    for (t, side, vr, e, Vb, Va, Wb, Wa) in r.impacts:
        p_before = s.M * Vb + s.m * (Vb + Wb)
        p_after = s.M * Va + s.m * (Va + Wa)
        assert p_after == pytest.approx(p_before, rel=1e-12, abs=1e-15)
        ke_b = 0.5 * s.M * Vb**2 + 0.5 * s.m * (Vb + Wb) ** 2
        ke_a = 0.5 * s.M * Va**2 + 0.5 * s.m * (Va + Wa) ** 2
        assert ke_a <= ke_b
        # the loss of a two-body impact: mu (1 - e^2) w^2 / 2 with the reduced mass mu
        assert ke_b - ke_a == pytest.approx(0.5 * mu * (1 - e * e) * Wb * Wb, rel=1e-9)
        assert side * Wb > 0  # moving into the wall it hits


def test_walls_never_crossed_and_short_spans_converge_with_the_step():
    s, r = _damper_run(t_end=1.0)
    assert np.all(np.abs(r.y[2]) <= s.d / 2 * (1 + 1e-9))
    T = 2 * math.pi / s.omega
    fine = simulate(s, [s.x0 * 3.2, 0.0, 0.3 * s.d, 0.0], 1.0, r.t, raise_on_stick=True, max_step=T / 600)
    assert len(fine.impacts) == len([i for i in r.impacts if i[0] <= 1.0])
    assert np.max(np.abs(fine.y[0] - r.y[0])) < 1e-7 * s.x0


def test_no_damper_no_effect_amplitude_is_the_averaged_limit_cycle():
    # eq. (11): A1 = sqrt(-4 alpha / (3 gamma)), valid for small alpha, gamma
    alpha, gamma = -0.02, 0.006
    A1 = math.sqrt(-4 * alpha / (3 * gamma))
    s = system_from_nondim(**PAPER, v_belt=3 * A1, alpha=alpha, beta=-0.005, gamma=gamma)
    t = np.linspace(25, 30, 5001)
    r = simulate(s, [s.x0 * (1 + A1), 0, 0, 0], 30.0, t, raise_on_stick=True)
    amp = (r.y[0].max() - r.y[0].min()) / 2 / s.x0
    assert amp == pytest.approx(A1, rel=0.02)
    assert np.mean(r.y[0]) / s.x0 == pytest.approx(1.0, abs=0.05)  # oscillates about x0 = F(V0)/k


def test_stick_phases_move_with_the_belt_and_end_at_the_static_limit():
    s = system_from_nondim(**PAPER, v_belt=1.2, alpha=-0.04, beta=-0.0099, gamma=0.0088, static={"s": 0.3})
    t = np.linspace(0, 4, 8001)
    r = simulate(s, [s.x0 * 3.0, 0.0, 0, 0], 4.0, t)
    assert len(r.sticks) >= 3
    Fs = 1.3 * s.kinetic(0.0)
    for a, b in r.sticks[:-1]:
        inside = (t > a + 1e-4) & (t < b - 1e-4)
        if inside.sum() < 3:
            continue
        assert np.allclose(r.y[1][inside], s.V0, rtol=1e-12)
        # displacement grows at the belt speed (finite differences of X, not the velocity state)
        assert np.allclose(np.diff(r.y[0][inside]) / np.diff(t[inside]), s.V0, rtol=1e-6)
        # released when the spring force k X reaches the static friction limit
        x_end = np.interp(b, t, r.y[0])
        assert s.k * x_end == pytest.approx(Fs, rel=2e-3)


def test_accelerometer_signal_integrates_to_the_displacement():
    s, _ = _damper_run()
    n = 2000
    q = bc._queries(0.5, n)
    res = simulate(s, [s.x0 * 3.2, 0.0, 0.3 * s.d, 0.0], q[-1] + 1e-6, q, raise_on_stick=True)
    X, acc = bc.clean_signals(res, n)
    dt = 1 / bc.FS
    v_half = res.y[1][0] + dt * np.cumsum(acc)  # V(t_i + dt/2), from the first half-sample velocity only
    X_rec = X[0] + dt * np.concatenate([[0.0], np.cumsum(v_half[:-1])])
    amp = (X.max() - X.min()) / 2
    assert np.max(np.abs(X_rec - X)) < 0.01 * amp
    # impacts show up as pulses whose area is the primary's velocity jump
    big = np.abs(acc) > 5 * np.median(np.abs(acc))
    assert big.any()


def test_generator_is_deterministic_and_keeps_the_truth_off_the_sheet():
    a = bc.generate(2)
    b = bc.generate(2)
    assert a[0] == b[0] and a[3] == b[3]
    np.testing.assert_array_equal(a[4], b[4])
    sheet, truth = a[0], a[1]
    assert "label" not in sheet and truth["label"] not in str(sheet)
    for key in ("alpha", "beta", "gamma"):
        ratio = sheet["friction"][key] / truth["nondim"][key]
        assert 0.9 <= ratio <= 1.1
    assert truth["half"] == "tune"
    level, label = bc.plan(2)
    assert truth["noise"]["level"] == level and truth["label"] == label


@pytest.mark.parametrize("first", [0, bc.FRESH_FIRST_SEED])
def test_schedule_balances_labels_and_noise_per_half(first):
    for half in ("tune", "holdout"):
        plans = [bc.plan(s) for s in bc.seeds(half, first)]
        assert len(plans) >= 48
        for lev in bc.NOISE_LEVELS:
            labs = [lab for lv, lab in plans if lv == lev]
            assert labs.count("none") == len(labs) // 3
            assert {lab for lab in labs} == {"none", *bc.EFFECTS}


def test_a_fresh_catalogue_shares_no_seed_and_needs_a_balanced_start():
    assert not set(bc.seeds("all", 0)) & set(bc.seeds("all", bc.FRESH_FIRST_SEED))
    with pytest.raises(ValueError):
        bc.seeds("holdout", 1000)


def test_evaluator_scores_outcomes_and_counts_a_crash(tmp_path):
    import blind_evaluate as be

    assert be.classify("none", "none") == "right"
    assert be.classify("none", "unexplained") == "false_alarm"
    assert be.classify("none", "stick_slip") == "false_alarm"
    assert be.classify("stick_slip", "spring_nonlinearity") == "false_alarm"
    assert be.classify("stick_slip", "none") == "miss"
    assert be.classify("stick_slip", "unexplained") == "miss"
    assert be.classify("stick_slip", be.TIMEOUT) == "failed"
    assert be.verdict_of({"verdict": {"effect": "none"}}) == "none"
    assert be.verdict_of({"verdict": "stick_slip"}) == "stick_slip"
    # a recording diagnose cannot read is counted as a crash, with its error line
    (tmp_path / "bad.csv").write_text("time_s,displacement_m\n0,1\n")
    (tmp_path / "bad.json").write_text('{"primary_mass_kg": 0.56, "spring_stiffness_N_per_m": 763.0}')
    verdict, d, note, _ = be.run_one(tmp_path / "bad.csv", tmp_path / "bad.json", timeout=120)
    assert verdict == be.CRASH and d is None and "exit 2" in note
    # impact visibility: medians per noise level and sensor over damper recordings only
    rows = [{"level": 0.01, "sensor": "displacement", "impacts_visible_fraction": f, "impacts_median_z": z}
            for f, z in ((0.1, 2.0), (0.3, 3.0), (0.2, 2.5))] + [{"level": 0.01, "sensor": "displacement"}]
    lines, table = be.visibility_table(rows)
    assert table == {"1 % displacement": {"n": 3, "visible_fraction": 0.2, "median_z": 2.5}}
    assert lines[-1] == "| 1 % | displacement | 3 | 20 % | 2.5 |"


def test_compliant_contact_lasts_the_hertz_time_and_rebounds_with_the_restitution():
    from blind_sim import _hertz_rebound, contact_damping_for

    # the undamped Hertz collision is elastic (independent of the damping calibration)
    assert _hertz_rebound(0.0) == pytest.approx(1.0, abs=1e-8)
    Tc, v_ref, chi = 2e-3, 0.5, 0.7
    M, m = 0.56, 0.056
    meff = M * m / (M + m)
    # Hertz: T = 2.943 (5 meff / (4 K))^(2/5) v^(-1/5), solved for K at (Tc, v_ref)
    K = 1.25 * meff * (2.943 / (Tc * v_ref**0.2)) ** 2.5
    s = system_from_nondim(**PAPER, v_belt=6.0, alpha=-0.04, beta=-0.0099, gamma=0.0088, rm=0.1, d0=1.1, chi=chi,
                           contact={"K": K, "Tc": Tc, "v_ref": v_ref})
    r = simulate(s, [s.x0 * 3.2, 0.0, 0.3 * s.d, 0.0], 1.0, np.linspace(0, 1, 101), raise_on_stick=True)
    assert len(r.contacts) > 8 and not r.impacts
    assert contact_damping_for(chi) > 0
    # the damped contact is a little longer than the elastic one; over 2 ms other forces change little
    dur = np.array([(b - a) * (v / v_ref) ** 0.2 for a, b, side, v, w in r.contacts])
    assert np.all((dur > Tc) & (dur < 1.2 * Tc))
    reb = np.median([w / v for a, b, side, v, w in r.contacts])
    assert reb == pytest.approx(chi, abs=0.03)


def test_a_grazing_impact_inside_one_step_is_not_missed():
    # the secondary's flight without walls (clearance huge), then walls placed just inside its first turning
    # point: it crosses for ~1e-4 s, far less than a step (T/60 ~ 3 ms), and must still hit
    kw = dict(**PAPER, v_belt=6.0, alpha=-0.04, beta=-0.0099, gamma=0.0088, rm=0.1, chi=0.7)
    free = system_from_nondim(**kw, d0=50.0)
    t = np.arange(0, 0.3, 1e-6)
    y0 = [free.x0 * 2.0, 0.0, 0.0, 0.2]
    Z = simulate(free, y0, 0.3, t, raise_on_stick=True).y[2]
    i = int(np.argmax(Z[: len(t) // 2 * 2]))
    assert 0 < i < len(t) - 1 and Z[i] > 0
    d0 = (Z[i] - 1e-8) / free.x0  # half clearance = d0 x0 just under the peak
    graze = system_from_nondim(**kw, d0=d0)
    r = simulate(graze, y0, 0.3, np.linspace(0, 0.3, 31), raise_on_stick=True)
    assert r.impacts, "the grazing crossing was missed"
    t_cross = t[np.argmax(Z > graze.d / 2)]
    assert r.impacts[0][0] == pytest.approx(t_cross, abs=2e-6)
    assert r.impacts[0][2] < 1e-3  # a grazing approach speed
