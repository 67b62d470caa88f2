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


def test_chebyshev_cubic_is_polyfit_on_its_nodes_and_returns_a_cubic_whole():
    V0, R = 0.3, 0.1
    p, rms = bc.chebyshev_cubic(lambda s: 1.0 + 2 * (s - V0) - 30 * (s - V0) ** 2 + 400 * (s - V0) ** 3, V0, R)
    assert p == pytest.approx([1.0, 2.0, -30.0, 400.0], rel=1e-9) and rms < 1e-12

    def h(s):
        return math.exp(-(((s - 0.33) / 0.05) ** 2))
    p, rms = bc.chebyshev_cubic(h, V0, R)
    x = V0 + R * np.cos(np.pi * (np.arange(bc.N_CHEB) + 0.5) / bc.N_CHEB)
    y = np.array([h(v) for v in x])
    c = np.polyfit(x - V0, y, 3)  # an independent solver on the same nodes
    assert p == pytest.approx(list(c[::-1]), rel=1e-7, abs=1e-9)
    assert rms == pytest.approx(float(np.sqrt(np.mean((y - np.polyval(c, x - V0)) ** 2))), rel=1e-7)
    assert rms > 0.05  # a bump of width R/2 is far from a cubic


@pytest.mark.parametrize("seed", range(8))
def test_a_friction_draw_is_all_beyond_the_cubic_over_the_slips_and_keeps_friction_positive(seed):
    rng = np.random.default_rng(seed)
    base = bc.draw_base(rng, "friction_higher_order")
    sys_off = bc.build(base)
    effect, eps, _ = bc.draw_effect(rng, "friction_higher_order", base, sys_off, 1.0, base["A1"], 1.0)
    s = bc.build(base, effect)
    fe, vel = s.friction_extra, base["A1"] * base["x0"] * s.omega
    assert fe["form"] in ("step_tanh", "bump_gauss", "bump_rational")
    assert abs(fe["centre"] - s.V0) <= 0.6 * vel and 0.25 * vel <= fe["w"] <= 0.8 * vel  # structure inside
    assert 0.004 <= abs(eps) <= 0.012
    # a sinusoid's slips, sampled uniformly in phase (not the generator's Chebyshev nodes): the added force
    # has RMS |eps| F0 there and no cubic part a refit could take up
    ds = vel * np.sin(np.linspace(0, 2 * np.pi, 4000, endpoint=False))
    f = np.array([s.friction_extra_force(s.V0 + v) for v in ds]) / s.F0
    assert float(np.sqrt(np.mean(f ** 2))) == pytest.approx(abs(eps), rel=1e-3)
    c = np.polyfit(ds, f, 3)
    assert float(np.sqrt(np.mean(np.polyval(c, ds) ** 2))) < 1e-3 * abs(eps)
    # the Taylor cubic at V0 would leave a large cubic part: what the old draws lost to the refit
    taylor = bc.build(base, {"friction_extra": {k: v for k, v in fe.items() if k != "cubic"}})
    ft = np.array([taylor.friction_extra_force(s.V0 + v) for v in ds]) / s.F0
    ct = np.polyfit(ds, ft, 3)
    assert float(np.sqrt(np.mean(np.polyval(ct, ds) ** 2))) > 0.1 * float(np.sqrt(np.mean(ft ** 2)))
    # positive over the slips (the generator also rejects a draw whose friction is not, where the motion goes)
    assert min(s.kinetic(s.V0 + v) for v in ds) > 0


def test_visibility_against_a_refitted_reference_counts_no_offset():
    from dataclasses import replace
    base = bc.draw_base(np.random.default_rng(5), "none")
    for k in ("rm", "d0", "chi"):
        base.pop(k, None)
    s = replace(bc.build(base), F1=0.0, F2=0.0, F3=0.0)  # constant friction: a harmonic oscillator about x0
    n, t_pre = 400, 0.05
    on = bc._run(s, [s.x0 * 1.5, 0.0, 0.0, 0.0], t_pre, n, no_stick=False)
    st = bc._stats(on, t_pre, n)
    moved = dict(st, mean_m=st["mean_m"] + 0.1 * st["amplitude_m"])
    # the default: the mean's shift counts
    v = bc.visibility(s, s, on, st, moved, t_pre, "spring_nonlinearity", True, 0.01)
    assert v["visible"] and v["short_rms_over_noise_sigma"] == 0.0 and "against" not in v
    # against a refitted reference the offset is fitted: the mean's shift is reported, not counted
    v = bc.visibility(s, None, on, st, None, t_pre, "friction_higher_order", True, 0.01, reference=(s, moved))
    assert not v["visible"] and v["mean_shift_over_amplitude"] == pytest.approx(0.1) and "against" in v
    # an equilibrium moved by F0 alone: X - X_ref from a common start is d (1 - cos wt) (d = dF0 / k); its
    # RMS over 3 periods is sqrt(1.5) d, less its mean d / sqrt(2)
    ref = replace(s, F0=s.F0 * 1.001, _extra_cache={})
    d = s.x0 * 0.001
    full = bc.visibility(s, ref, on, st, st, t_pre, "friction_higher_order", True, 1.0)
    fit = bc.visibility(s, None, on, st, None, t_pre, "friction_higher_order", True, 1.0, reference=(ref, st))
    sig = st["amplitude_m"]
    assert full["short_rms_over_noise_sigma"] * sig == pytest.approx(math.sqrt(1.5) * d, rel=0.02)
    assert fit["short_rms_over_noise_sigma"] * sig == pytest.approx(d / math.sqrt(2), rel=0.02)


def test_friction_visibility_restarts_the_reference_after_every_impact():
    """friction_higher_order is judged against a reference started again from the true state after each
    impact (bc.RESTARTED_AT_IMPACTS). Check on a harmonic primary (constant friction) with a damper: the
    system restarted against itself leaves nothing, and a reference whose equilibrium is moved by
    dF0 / k = d differs within each flight by d (1 - cos(omega (t - t_impact))), the no-damper test's
    law started again at every impact (times from the simulation's impact list)."""
    from dataclasses import replace
    from blind_sim import simulate

    base = bc.draw_base(np.random.default_rng(11), "restitution_velocity")
    s = replace(bc.build(base), F1=0.0, F2=0.0, F3=0.0)
    T = 2 * math.pi / s.omega
    y0 = [s.x0 + 0.9 * (s.x0 * base["A1"]), 0.0, 0.0, 0.3 * s.x0 * s.omega]
    tq = np.linspace(0, 3 * T, 600)
    run = simulate(s, y0, tq[-1] + 1e-9, tq)
    imps = [i[0] for i in run.impacts]
    assert len(imps) >= 4  # flights to restart
    same = bc.restarted_at_impacts(s, s, np.array(y0), tq, run.impacts, False)
    assert np.max(np.abs(same - run.y[0])) < 1e-9 * s.x0 * base["A1"] * 1e3
    ref = replace(s, F0=s.F0 * 1.001, _extra_cache={})
    d = s.x0 * 0.001
    got = run.y[0] - bc.restarted_at_impacts(s, ref, np.array(y0), tq, run.impacts, False)
    last = np.array([max([0.0] + [ti for ti in imps if ti < t]) for t in tq])
    want = -d * (1 - np.cos(s.omega * (tq - last)))  # the reference sits d higher
    assert np.sqrt(np.mean((got - want) ** 2)) < 0.05 * np.sqrt(np.mean(want ** 2))
    # and much less than from one common start, where the impacts carry the difference on
    far = run.y[0] - simulate(ref, y0, tq[-1] + 1e-9, tq).y[0]
    assert np.sqrt(np.mean(got ** 2)) < np.sqrt(np.mean(far ** 2))
