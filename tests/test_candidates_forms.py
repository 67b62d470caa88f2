"""Candidates in general forms (runtime/candidate_forms.py) recover laws that are not in their basis.

The recordings come from a simulation written here (solve_ivp, SI, the paper's rig): a spring with a
tanh^2 term and a Stribeck (exponential) friction term with nothing up to the cubic at the belt
speed, the forms of the blind catalogue's design (docs/blind_catalogue_design.md), not Chebyshev
polynomials. The fitted force curve is compared with the injected one after removing from both what the
baseline itself fits (a constant and linear part for the spring, everything up to the cubic for the
friction), over the recording's own samples; the candidate's basis is rebuilt here from numpy's
Chebyshev series, not from the generated kernel.
"""
import math
import sys

import numpy as np
import pytest
from numpy.polynomial import chebyshev
from scipy.integrate import solve_ivp

from diagnose_catalogue import PAPER, write
from synthetic import cubic_friction

from impactdamper.runtime.diagnose import diagnose
from impactdamper.runtime.recording import load_recording

NOISE = 1e-5  # m: 0.04 % of the 25 mm amplitude
M, K, X0, V0 = PAPER["M"], PAPER["k"], PAPER["x0"], PAPER["V0"]
OMEGA = math.sqrt(K / M)
A1 = math.sqrt(-4 * PAPER["alpha"] / (3 * PAPER["gamma"]))  # eq. (11): the limit cycle's amplitude / x0
SPRING_C, SPRING_L = 0.2, A1 * X0  # k x c tanh^2(x / L)
# eps k x0 (exp(-s/w) - its cubic Taylor at V0) / its largest over the motion's slip (w in m/s); stronger
# than the blind design's 0.02-0.06 of its largest over 1.3 x the slip range, whose part beyond the cubic
# is at this recording's noise level (the motion's slip stays well inside where the remainder peaks)
STRIBECK_EPS, STRIBECK_W = 0.1, 0.4


def spring_extra(x):
    return K * x * SPRING_C * np.tanh(x / SPRING_L) ** 2


def stribeck_extra(s):
    """exp(-s/w) minus its Taylor cubic at V0, scaled to eps k x0 at its largest over the slip V0 +- A1 x0 omega."""
    def raw(s):
        d = (s - V0) / STRIBECK_W
        return np.exp(-s / STRIBECK_W) - math.exp(-V0 / STRIBECK_W) * (1 - d + d**2 / 2 - d**3 / 6)

    span = np.linspace(V0 - A1 * X0 * OMEGA, V0 + A1 * X0 * OMEGA, 401)
    return STRIBECK_EPS * K * X0 * raw(s) / np.max(np.abs(raw(span)))


def simulate(effect, duration=8.0, fs=2000.0, seed=1):
    F = cubic_friction(**PAPER)

    def rhs(t, y):
        X, V = y
        f = F(V0 - V) + (stribeck_extra(V0 - V) if effect == "friction" else 0.0)
        spring = K * X + (spring_extra(X - X0) if effect == "spring" else 0.0)
        return [V, (f - spring) / M]

    t = np.arange(int(duration * fs)) / fs
    # start on the limit cycle's amplitude: the recording's range is the steady motion's
    sol = solve_ivp(rhs, (0, t[-1]), [X0 * (1 + A1), 0.0], t_eval=t, method="DOP853", rtol=1e-10, atol=1e-13)
    X, V = sol.y
    Xn = X + NOISE * np.random.default_rng(seed).standard_normal(len(X))
    return t, X, V, Xn


def _without(curve, cols):
    """The part of `curve` (over samples) outside the span of `cols`: what the baseline cannot absorb."""
    A = np.column_stack(cols)
    return curve - A @ np.linalg.lstsq(A, curve, rcond=None)[0]


def _best_error(curve, x, first, n, baseline_cols):
    """RMS error of the best fit of `curve` by the baseline's columns and n powers x^first .. (over samples)."""
    scale = np.max(np.abs(x))
    return float(np.sqrt(np.mean(_without(curve, baseline_cols + [(x / scale) ** (first + j) for j in range(n)]) ** 2)))


def _run(tmp_path, effect):
    t, X, V, Xn = simulate(effect)
    d = diagnose(load_recording(write(tmp_path, effect, t, Xn, PAPER)))
    cands = {c["effect"]: c for c in d["candidates"]}
    return X, V, d, cands


def _fitted_curve(params, prefix, x, var, keep):
    """sum_j a_j g_j, g_j = T_j((x - centre) / half) less its Taylor polynomial of degree `keep` at x = 0
    (the basis as derivation/extensions.py states it), built here from numpy's Chebyshev series."""
    n = int(params["basis_size"])
    orders = [int(k[len(prefix):]) for k in params if k.startswith(prefix) and k[len(prefix):].isdigit()]
    assert len(orders) == n
    c, h = params[f"{var}_centre"], params[f"{var}_half_range"]
    z, z0 = (x - c) / h, -c / h
    out = np.zeros_like(x)
    for j in orders:
        T = chebyshev.Chebyshev.basis(j)
        taylor = sum(T.deriv(m)(z0) * (z - z0) ** m / math.factorial(m) if m else T(z0) for m in range(keep + 1))
        out += params[f"{prefix}{j}"] * (T(z) - taylor)
    return out


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    return {e: _run(tmp_path_factory.mktemp(e), e) for e in ("clean", "spring", "friction")}


def test_tanh_squared_spring_is_recovered(runs):
    X, V, d, cands = runs["spring"]
    assert d["verdict"]["effect"] == "spring_nonlinearity", d["verdict"]
    c = cands["spring_nonlinearity"]
    p = c["params"]
    x0, w = d["baseline"]["params"]["x0"], p["omega_refit_rad_per_s"]  # the unit k x0 of the refitted model
    x = X - X0  # from the equilibrium, where the recording's offset sits
    fitted = w**2 * x0 * _fitted_curve(p, "k", x / x0, "displacement", 1)  # force per unit mass, m/s^2
    injected = spring_extra(x) / M
    fit_r, inj_r = _without(fitted, [np.ones_like(x), x]), _without(injected, [np.ones_like(x), x])
    rms_inj = float(np.sqrt(np.mean(inj_r**2)))
    # tolerance: what the chosen number of basis functions (powers x^2 .. of the span) can do at best
    # (a least-squares fit of the injected law here), plus three standard errors of the fitted curve
    se = c["errors"]["rms_force (units k x0)"] * w**2 * x0
    assert se < 0.03 * rms_inj
    best = _best_error(injected, x, 2, int(p["basis_size"]), [np.ones_like(x), x])
    assert best < 0.15 * rms_inj  # the basis can represent the law
    assert np.sqrt(np.mean((fit_r - inj_r) ** 2)) < 1.5 * best + 3 * se
    assert p["basis_size"] >= 2  # tanh^2 x is not one Chebyshev term


def test_stribeck_friction_is_recovered(runs):
    X, V, d, cands = runs["friction"]
    assert d["verdict"]["effect"] == "friction_higher_order", d["verdict"]
    c = cands["friction_higher_order"]
    p = c["params"]
    x0, w = d["baseline"]["params"]["x0"], p["omega_refit_rad_per_s"]
    w_base = d["baseline"]["params"]["omega"]  # u' = X' / (x0 omega) is the baseline's scaled velocity
    # eq. (6): u'' + u + h(u') + f(u') = 0, so the extra friction force per unit mass is -omega^2 x0 f
    fitted = -(w**2) * x0 * _fitted_curve(p, "c", V / (x0 * w_base), "velocity", 3)
    injected = stribeck_extra(V0 - V) / M
    cubic = [V**j for j in range(4)]
    fit_r, inj_r = _without(fitted, cubic), _without(injected, cubic)
    rms_inj = float(np.sqrt(np.mean(inj_r**2)))
    se = c["errors"]["rms_force (units k x0)"] * w**2 * x0
    assert se < 0.03 * rms_inj
    best = _best_error(injected, V, 4, int(p["basis_size"]), cubic)
    assert best < 0.15 * rms_inj
    assert np.sqrt(np.mean((fit_r - inj_r) ** 2)) < 1.5 * best + 3 * se


def test_clean_recording_picks_the_smallest_basis_and_gains_little(runs):
    _, _, d, cands = runs["clean"]
    assert d["verdict"]["effect"] == "none", d["verdict"]
    for eid in ("spring_nonlinearity", "friction_higher_order"):
        c = cands[eid]
        assert c["params"]["basis_size"] == 1, (eid, c["params"])
        assert not c["accepted"]
        assert abs(c["gain"]) < 0.02 and c["cv_gain"] < 0.02, (eid, c["gain"], c["cv_gain"])
        # the detection limit of the law's size is reported, from its standard error, per parity of the law
        assert 0 < c["detection_limit"]["rms_force, odd law (units k x0)"] < 0.05


def test_the_clean_recordings_odd_law_limit_is_where_a_spring_starts_being_named(runs, tmp_path, monkeypatch):
    """The detection limit means what the verdict does: the clean recording states the RMS an odd spring law
    (units k x0) must reach to be named; the tanh^2 spring (odd) injected at twice that is named, at half of it
    it is not. (An even law's limit is far larger: on a near-harmonic motion it moves the motion as the
    baseline's X'^2 friction term does.)"""
    X, _, d, cands = runs["clean"]
    lim = cands["spring_nonlinearity"]["detection_limit"]
    odd = lim["rms_force, odd law (units k x0)"]
    assert lim["rms_force, even law (units k x0)"] > 5 * odd
    x = X - X0
    per_c = float(np.sqrt(np.mean(_without(K * x * np.tanh(x / SPRING_L) ** 2, [np.ones_like(x), x]) ** 2))) / (K * X0)
    for factor, named in ((2.0, True), (0.5, False)):
        monkeypatch.setattr(sys.modules[__name__], "SPRING_C", factor * odd / per_c)
        t, _, _, Xn = simulate("spring")
        v = diagnose(load_recording(write(tmp_path, f"odd{factor}", t, Xn, PAPER)))["verdict"]
        assert (v["effect"] == "spring_nonlinearity") == named, (factor, v)


# --- restitution as a curve of impact speed --------------------------------------------------------
DAMPER = dict(m=0.056, d=0.024, chi=0.75)  # rm = 0.1, d0 = 1.2
POWER_P, V_REF = 0.3, 0.4  # e(v) = chi (v / V_REF)^-p, the blind design's power law (v in m/s)


def restitution_of(v):
    return min(0.98, DAMPER["chi"] * (abs(v) / V_REF) ** -POWER_P)


def simulate_damper(duration=8.0, fs=2000.0, seed=2, law=restitution_of, speeds=None):
    """Primary and loose mass between two walls (rigid impacts, momentum kept, e = law(v) of the impact
    speed; each impact speed appended to `speeds` if given)."""
    F = cubic_friction(**PAPER)
    m, half = DAMPER["m"], DAMPER["d"] / 2

    def rhs(t, y):
        return [y[1], (F(V0 - y[1]) - K * y[0]) / M, y[3], 0.0]

    def right(t, y):
        return half - (y[2] - y[0])

    def left(t, y):
        return half + (y[2] - y[0])

    right.terminal = left.terminal = True
    right.direction = left.direction = -1
    t_eval = np.arange(int(duration * fs)) / fs
    out = np.empty(len(t_eval))
    t, y = 0.0, np.array([X0 * (1 + A1), 0.0, X0 * (1 + A1), 0.0])
    while t < t_eval[-1] - 1e-12:
        sol = solve_ivp(rhs, (t, t_eval[-1]), y, events=[right, left], method="DOP853", rtol=1e-10, atol=1e-13,
                        dense_output=True)
        sel = (t_eval >= t) & (t_eval <= sol.t[-1])
        out[sel] = sol.sol(t_eval[sel])[0]
        t, y = sol.t[-1], sol.y[:, -1].copy()
        if sol.status == 1:  # an impact: momentum kept, relative velocity reversed times e(v)
            V, V2 = y[1], y[3]
            e = law(V - V2)
            if speeds is not None:
                speeds.append(abs(V - V2))
            P = M * V + m * V2
            y[1] = (P - m * e * (V - V2)) / (M + m)
            y[3] = y[1] + e * (V - V2)
    return t_eval, out + NOISE / 3 * np.random.default_rng(seed).standard_normal(len(out))


def test_power_law_restitution_is_recovered(tmp_path):
    t, X = simulate_damper()
    d = diagnose(load_recording(write(tmp_path, "damper", t, X, PAPER, DAMPER)))
    c = next(c for c in d["candidates"] if c["effect"] == "restitution_velocity")
    p = c["params"]
    n = int(p["nodes"])
    nodes = np.array([p[f"speed_node{j + 1} (m/s)"] for j in range(n)])
    chi = np.array([p[f"chi_node{j + 1}"] for j in range(n)])
    se = np.array([c["errors"][f"chi_node{j + 1}"] for j in range(n)])
    s = np.linspace(nodes[0], nodes[-1], 200)
    truth = np.array([restitution_of(v) for v in s])
    # what n straight pieces through these nodes can do at best, plus the noise of the node values
    best = np.interp(s, nodes, [restitution_of(v) for v in nodes])
    tol = np.max(np.abs(best - truth)) + 4 * np.max(se)
    assert np.max(np.abs(np.interp(s, nodes, chi) - truth)) < tol, (nodes, chi, se)
    assert tol < 0.3 * (truth.max() - truth.min())  # the check is tighter than the law's own variation
    assert c["cv_gain"] > 0.05 and c["delta_bic"] > 10


def test_a_cliff_in_the_restitution_is_not_taken_for_a_restitution_law(tmp_path):
    """e dropping from 0.95 to 0.5 within 4 % of impact speed (|de / d ln v| ~ 11, where contact laws stay
    under 0.3): the curve that fits it is set aside as no restitution law (the blind catalogue's false alarms
    had such cliffs), with the reason; the power law above (|de / d ln v| = 0.3 e) is kept. A curve of fewer
    nodes that is a law may stand in (a true power law's curve of many nodes can turn a cliff between close
    nodes: blind seed 120, tests/test_rival_effects.py), but it does not explain the cliff's misfit."""
    speeds = []
    simulate_damper(speeds=speeds)
    v_step = float(np.median(speeds))

    def cliff(v):
        return 0.95 - 0.45 * min(1.0, max(0.0, (abs(v) - v_step) / (0.04 * v_step) + 0.5))

    t, X = simulate_damper(law=cliff)
    d = diagnose(load_recording(write(tmp_path, "cliff", t, X, PAPER, DAMPER)))
    c = next(c for c in d["candidates"] if c["effect"] == "restitution_velocity")
    assert "faster than any contact law" in c["note"], c
    assert not c["accepted"] and d["verdict"]["effect"] != "restitution_velocity"


def test_a_restitution_rising_with_impact_speed_is_not_taken_for_a_restitution_law(tmp_path):
    """The power law above with a rise of 0.25 over the middle half of its impact speeds (|de / d ln v| about
    0.3 there, under the cliff rule's 1): no contact law gives a restitution that grows with impact speed
    (power laws v^-p and the viscoelastic 1 - e ~ v^(1/5) fall), so a curve that rises between two nodes
    is set aside with the reason, whatever its Delta BIC (a zigzag over groups of impacts the motion sorts
    by speed looks like this to the curve)."""
    speeds = []
    simulate_damper(speeds=speeds)
    lo, hi = np.quantile(speeds, [0.25, 0.75])

    def rising(v):
        return min(0.98, restitution_of(v) + 0.25 * min(1.0, max(0.0, (abs(v) - lo) / (hi - lo))))

    t, X = simulate_damper(law=rising)
    d = diagnose(load_recording(write(tmp_path, "rising", t, X, PAPER, DAMPER)))
    c = next(c for c in d["candidates"] if c["effect"] == "restitution_velocity")
    assert "where every contact law falls" in (c.get("note") or ""), c
    assert not c["accepted"] and d["verdict"]["effect"] != "restitution_velocity"


def test_each_law_is_told_from_the_other_fitted_beside_it(runs):
    """A law of u and a law of u' can take up part of each other's residual; the one named must still take
    up its residual with the other fitted beside it (Delta BIC > 10), and more than the other then does."""
    for effect, named, other in (("spring", "spring_nonlinearity", "friction_higher_order"),
                                 ("friction", "friction_higher_order", "spring_nonlinearity")):
        _, _, d, cands = runs[effect]
        assert d["verdict"]["effect"] == named
        rival = cands[other]
        b = cands[named].get("beside_other")
        if rival["delta_bic"] > 10 and rival["gain"] > 0.1:  # a rival: the joint fit must have been made
            assert b is not None and b["other"] == other
        if b is not None:
            assert b["delta_bic"] > 10 and b["delta_bic"] > b["other_delta_bic"]


def test_the_slowest_node_does_not_decide_whether_a_curve_is_a_restitution_law(tmp_path):
    """Blind seed 3145 (0.1 % noise, displacement): e = chi (v / v_ref)^-0.44, capped at 1 by the simulator.
    The fitted curve's slowest node (the smallest approach speeds, whose error the secondary's flight shares
    with its jump) comes out well above 1 (on clean recordings of the tune halves 1.3-3.5 where the truth
    is 0.75); judged on it, the true restitution was set aside as 'an impact giving energy' and a clearance
    named instead. Judged on the other nodes, the restitution is named; since the slowest node above 1 is left
    out of the curve (constant below its second node), the curve's first node is below 1."""
    import blind_catalogue as bc

    csv, rig, sheet, truth, t = bc.write_for_test(tmp_path, 3145)
    assert truth["label"] == "restitution_velocity"
    d = diagnose(load_recording(csv, rig))
    c = next(c for c in d["candidates"] if c["effect"] == "restitution_velocity")
    assert c["applicable"], c
    assert c["params"]["chi_node1"] <= 1.0
    assert d["verdict"]["effect"] == "restitution_velocity"


def test_a_restitution_curve_does_not_rest_on_a_slowest_node_above_one(tmp_path):
    """Blind tune seed 116 (displacement, 0.3 %; the simulator's clearance 22 % longer than the sheet's,
    one restitution): the slowest impact's approach speed is nearly zero (grazing), and a curve through it
    read a restitution of 2.4 there, which took up Delta BIC 562 of the impact law. No passive impact returns
    energy: that node is left out (the curve constant below its second node), and what is left shows no
    speed dependence (the truth has none). Since the gaps keep the sheet's frequency where the flights' fits
    them no better (gap_search.flights_prefer: 7.5 % high here, worse by 14 noise variances), the impacts found
    give a curve rising with speed, set aside before its nodes are read (not a restitution law either)."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import blind_catalogue as bc

    from impactdamper.runtime.baseline import build_context
    from impactdamper.runtime.candidate_forms import candidate_restitution, curve_of
    from impactdamper.runtime.recording import load_recording
    from impactdamper.runtime.verdict import score_candidate

    csv, rig, sheet, truth, t = bc.write_for_test(tmp_path, 116)
    assert truth["label"] == "clearance_asymmetry" and truth["true"]["restitution"] is None
    ctx = build_context(load_recording(csv, rig))
    res = candidate_restitution(ctx)
    if res["group"] is None:  # set aside whole: no restitution law read off the grazing impact either
        assert "rises" in res["note"], res["note"]
        return
    nodes, chis = curve_of(res["params"])
    assert chis[0] <= 1.0 and nodes[0] > 0.1  # (the grazing impact's speed is below 0.01 m/s)
    s = score_candidate(ctx, "restitution_velocity", res)
    assert s["delta_bic"] < 10, s["delta_bic"]


def test_a_half_on_which_no_law_keeps_the_frequency_gains_nothing_held_out(tmp_path, monkeypatch):
    """The held-out gain repeats the whole procedure on each half: where no basis size fitted on the
    training half keeps the natural frequency (candidate_forms._pick_size gives None), the procedure fits
    no law there, and that half's held-out gain is 0, not the 1-term law's (which the whole fit would have
    set aside). Forced here on the tanh^2 spring's recording, whose law gains on both halves otherwise."""
    from impactdamper.runtime import candidate_forms
    from impactdamper.runtime.baseline import build_context

    t, X, V, Xn = simulate("spring")
    ctx = build_context(load_recording(write(tmp_path, "spring", t, Xn, PAPER)))
    whole = candidate_forms.candidate_spring(ctx)
    assert whole["cv_gain"] > 0.2, whole["cv_gain"]  # the premise: the law gains held out
    pick = candidate_forms._pick_size
    monkeypatch.setattr(candidate_forms, "_pick_size",
                        lambda wf, F, sigma, w, rows=None: pick(wf, F, sigma, w) if rows is None else None)
    forced = candidate_forms.candidate_spring(ctx)
    assert forced["params"]["basis_size"] == whole["params"]["basis_size"]
    assert forced["cv_gain"] == 0.0
    assert "counts 0" in forced["note"] and "note" not in whole  # said in the output, not silent
