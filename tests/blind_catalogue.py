"""Blind randomized test catalogue for `impactdamper diagnose` (issue 11, "Proof").

    python tests/blind_catalogue.py --out DIR [--half tune|holdout|all] [--subset N] [--jobs 1]

writes DIR/<id>.csv + DIR/<id>.json (the rig sheet a user would have) and DIR/truth/<id>.json (label,
strength, all true parameters, noise, visibility metrics) apart from the sheet. Even seeds are the tune half,
odd seeds the holdout half; a recording depends on its seed only. The design (forms, ranges, the visibility
criterion) is described in docs/blind_catalogue_design.md. Simulator: tests/blind_sim.py (SI).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy.signal import butter, lfilter

sys.path.insert(0, str(Path(__file__).resolve().parent))
from blind_sim import Diverged, Sticks, simulate, system_from_nondim  # noqa: E402

PER_HALF = 63  # 3 noise levels x 21 label slots
FS = 2000.0
DURATION = 10.0
NOISE_LEVELS = (0.001, 0.003, 0.01)  # of the amplitude
EFFECTS = ("spring_nonlinearity", "friction_higher_order", "restitution_velocity", "secondary_friction",
           "contact_compliance", "stick_slip", "clearance_asymmetry")
NEEDS_DAMPER = {"restitution_velocity", "secondary_friction", "contact_compliance", "clearance_asymmetry"}
# 21 slots: one clean recording in every three; each effect twice
SCHEDULE = [lab for q in range(7) for lab in ("none", EFFECTS[q], EFFECTS[(q + 3) % 7])]
RIGS = {  # name: (M kg, k N/m, x0 m)
    "paper": (0.56, 763.0, 0.010),
    "second": (0.35, 1400.0, 0.006),
    "third": (1.2, 3000.0, 0.008),
}
# visibility (noise-free, effect on vs off): short span from a common state, or steady statistics
VIS_SHORT = 1.0  # RMS difference over the first 3 periods from the same state, in units of the noise sigma
VIS_AMPLITUDE = 0.05  # relative change of the amplitude over the recording
VIS_MEAN = 0.02  # shift of the mean, / amplitude
VIS_RATE = 0.15  # relative change of the impact rate
VIS_STICK = 0.02  # fraction of time stuck (stick_slip)
MAX_ATTEMPTS = 60  # (10 until seed 2501 found no valid draw in 10, 30 until seeds 6203 and 6281, friction beyond the
# cubic, found none in 30: they drew in 34 and 35; a seed that drew within fewer attempts is unchanged)
MIN_IMPACT_RATE = 4.0  # per second, with a damper (fewer: the damper has quenched the motion)
MIN_AMPLITUDE_D0 = 0.7  # with a damper, amplitude >= 0.7 d/2 (else quenched)


# The held-out half scored in the README (`make catalogue`): seeds from here (odd) were generated and
# scored once, after the methods were frozen. The earlier held-out halves (seeds 1-125, 1009-1133,
# 2017-2141, 2143-2267, 2269-2393, 2395-2519, 2521-2645, 2647-2771, 2773-2897, 2899-3023, 3025-3149, 3151-3275, 3277-3401, 3403-3527, 3529-3653, 3655-3779, 3781-3905, 3907-4031, 4033-4157, 4159-4283, 4285-4409, 4411-4535, 4537-4661, 4663-4787, 4789-4913, 4915-5039, 5041-5165, 5167-5291, 5293-5417, 5419-5543, 5545-5669, 5671-5795, 5797-5921) had been looked at while the methods were developed; seeds 2016-2140
# even are the second tune half (4663-4787 scored once with 00efb34, docs/heldout-4662-report.md; 4789-4913
# with the same methods, docs/heldout-4788-scores.json; the false alarms of both looked at; 4915-5039 with
# a192df7, docs/heldout-4914-scores.json, its false alarm looked at; 5167-5291 with the methods of
# 2c894c1 as a replicate, docs/heldout-5166-scores.json; 5041-5165 with 2c894c1, docs/heldout-5040-scores.json;
# 5293-5417 with 68acf08, docs/heldout-5292-scores.json, its false alarm looked at; 5419-5543 with e1bb5f9,
# docs/heldout-5418-scores.json, its false alarm looked at; 5545-5669 with 8f5a45e, docs/heldout-5544-scores.json,
# its false alarms looked at; 5671-5795 with b7af9ba, docs/heldout-5670-scores.json, its misses looked at;
# 5797-5921 with f1689eb, docs/heldout-5796-scores.json, its false alarm looked at; 5923-6047 with 0ff247a,
# docs/heldout-5922-scores.json, its false alarms looked at; 6049-6173 with 2b54da7,
# docs/heldout-6048-scores.json, its false alarms and misses looked at; 6175-6299 with a9b3c15,
# docs/heldout-6174-scores.json, its false alarm looked at; 6301-6425 with 75714c3,
# docs/heldout-6300-scores.json, its false alarm looked at; 6427-6551 with f057f14,
# docs/heldout-6426-scores.json, its false alarms looked at; 6553-6677 with 654f7f3,
# docs/heldout-6552-scores.json, its false alarm and misses looked at; 6679-6803 with c06f625,
# docs/heldout-6678-scores.json, its false alarm looked at).
# The next fresh half starts at 6930.
FRESH_FIRST_SEED = 6804

# the start of the reason of each seed test that failed on its new recording, kept as a strict xfail
RECORDING_CHANGED = ("Recording changed when the test simulators were made bit-reproducible "
                     "(tests/fp_reproducible.py, 2026-12-23)")


def seeds(half, first=0):
    """The half's seeds from `first` (a multiple of 2 x PER_HALF keeps every level and label balanced):
    0 is the catalogue the methods were first tuned on; a new `first` is a catalogue nobody has seen."""
    if first % (2 * PER_HALF):
        raise ValueError(f"first seed {first} is not a multiple of {2 * PER_HALF}: the schedule would be unbalanced")
    n = 2 * PER_HALF
    return {"tune": range(first, first + n, 2), "holdout": range(first + 1, first + n, 2),
            "all": range(first, first + n)}[half]


def plan(seed):
    j = seed // 2
    return NOISE_LEVELS[j % 3], SCHEDULE[(j // 3) % len(SCHEDULE)]


def _u(rng, lo, hi):
    return float(rng.uniform(lo, hi))


def _signed(rng, lo, hi):
    return float(rng.choice([-1.0, 1.0]) * rng.uniform(lo, hi))


def draw_base(rng, label):
    """Rig, friction (non-dimensional, eq. (6)), damper, belt speed. The limit-cycle amplitude A1 of eq. (11)
    is drawn above 2 d0 so the damper works in the impacting regime the paper studies (below it the
    damper often quenches the motion to an irregular small one)."""
    rig = str(rng.choice(list(RIGS)))
    M, k, x0 = RIGS[rig]
    damper = label in NEEDS_DAMPER or rng.uniform() < 0.8
    dam = {"rm": _u(rng, 0.08, 0.15), "chi": _u(rng, 0.6, 0.85), "d0": _u(rng, 0.8, 1.6)} if damper else {}
    A1 = _u(rng, max(2.0, 2.0 * dam.get("d0", 0.0)), 3.6)
    gamma = _u(rng, 0.006, min(0.012, 0.08 / (0.75 * A1**2)))
    nd = {"alpha": -0.75 * gamma * A1**2, "beta": _u(rng, -0.015, 0.003), "gamma": gamma}
    if label == "stick_slip":
        v_belt = _u(rng, 0.35, 0.8) * A1
    else:
        v_belt = _u(rng, 1.7, 2.4) * A1
    return {"rig": rig, "M": M, "k": k, "x0": x0, **nd, "v_belt": v_belt, "A1": A1, **dam}


def build(base, effect=None, d_true=None):
    kw = {k: base[k] for k in ("rm", "d0", "chi") if k in base}
    if d_true is not None:
        kw["d0"] = d_true / (2 * base["x0"])
    return system_from_nondim(base["M"], base["k"], base["x0"], base["v_belt"], base["alpha"], base["beta"],
                              base["gamma"], **kw, **(effect or {}))


def draw_effect(rng, label, base, sys_off, v_imp, amp, scale):
    """The effect's physics and a scalar strength; `scale` >= 1 widens the strength on redraws.
    amp: the effect-free motion's amplitude / x0 (scales the spring and friction laws)."""
    x0, A1, V0 = base["x0"], amp, sys_off.V0
    vel = A1 * x0 * sys_off.omega
    if label == "spring_nonlinearity":
        if rng.uniform() < 0.5:
            c = _signed(rng, 0.08, 0.3) * scale
            c = max(c, -0.6)
            return {"spring": {"form": "tanh2", "c": c, "L": _u(rng, 0.7, 1.5) * A1 * x0}}, c, "c of k x (1 + c tanh^2(x/L))"
        q, r = _signed(rng, 0.03, 0.12) * scale, _signed(rng, 0.01, 0.05) * scale
        return ({"spring": {"form": "quad_quartic", "q": q, "r": r, "L": A1 * x0}}, math.hypot(q, r),
                "|(q, r)| of k (x + q x^2/L + r x^4/L^3)")
    if label == "friction_higher_order":
        # a structure inside the slips the motion visits (V0 +- vel): a smooth step (a Stribeck-type drop
        # or rise) or a bump (dip), centred within 0.6 vel of V0, width comparable to vel; its least-squares
        # cubic over those slips is taken out, so what is added is all beyond the cubic (a refit of alpha,
        # beta, gamma and the offset cannot take it up) and eps is its RMS there
        form = str(rng.choice(["step_tanh", "bump_gauss", "bump_rational"]))
        centre = V0 + _u(rng, -0.6, 0.6) * vel
        w = _u(rng, 0.25, 0.7) * vel if form == "step_tanh" else _u(rng, 0.3, 0.8) * vel
        fe = {"form": form, "centre": centre, "w": w, "eps": _signed(rng, 0.004, 0.012) * scale, "norm": 1.0}
        probe = build(base, {"friction_extra": dict(fe)})
        fe["cubic"], fe["norm"] = chebyshev_cubic(probe._extra_shape, V0, vel)
        fe["slip_range"] = [V0 - vel, V0 + vel]
        return ({"friction_extra": fe}, fe["eps"],
                "eps: RMS of the friction beyond its least-squares cubic over the effect-free motion's slips "
                "(V0 +- its velocity amplitude, time-weighted as a sinusoid's), / F(V0)")
    if label == "restitution_velocity":
        chi = base["chi"]
        if rng.uniform() < 0.5:
            p = min(_u(rng, 0.15, 0.5) * scale, 1.2)
            return ({"restitution": {"form": "power", "e_ref": chi, "v_ref": v_imp, "p": p}}, p,
                    "p of e = chi (v/v_ref)^-p")
        e_hi = min(1.0, chi + _u(rng, 0.1, 0.25) * scale)
        vs = v_imp * _u(rng, 0.5, 1.5)
        E = math.exp(-v_imp / vs)
        e_lo = (chi - e_hi * E) / (1 - E)
        if e_lo < 0.05:
            e_lo = 0.05
        return ({"restitution": {"form": "exp", "e_lo": e_lo, "e_hi": e_hi, "v_star": vs}}, e_hi - e_lo,
                "e_hi - e_lo of e = e_lo + (e_hi - e_lo) exp(-v/v*)")
    if label == "secondary_friction":
        m, om = sys_off.m, sys_off.omega
        if rng.uniform() < 0.5:
            kap = _u(rng, 0.05, 0.4) * scale
            return {"drag": {"c": kap * m * om, "mu": 0.0, "w": 1.0}}, kap, "c / (m omega), viscous"
        mu, kap = _u(rng, 0.03, 0.25) * scale, _u(rng, 0.0, 0.15)
        return ({"drag": {"c": kap * m * om, "mu": mu, "w": 0.01 * x0 * om}}, mu,
                "mu of Coulomb (tanh) + viscous drag, with c / (m omega) = %.3g" % kap)
    if label == "contact_compliance":
        Tc = _u(rng, 2e-3, 8e-3) * min(scale, 2.0)
        M, m = sys_off.M, sys_off.m
        meff = M * m / (M + m)
        # Hertz contact duration T = 2.943 (5 meff / (4 K))^(2/5) v^(-1/5), at the typical impact speed
        K = 1.25 * meff * (2.943 / (Tc * v_imp**0.2)) ** 2.5
        return {"contact": {"K": K, "Tc": Tc, "v_ref": v_imp}}, Tc, "contact duration at the typical impact speed, s"
    if label == "stick_slip":
        s = _u(rng, 0.1, 0.6) * scale
        return {"static": {"s": s}}, s, "s of static friction (1 + s) F_k(0+)"
    if label == "clearance_asymmetry":
        delta = _signed(rng, 0.08, 0.25) * min(scale, 1.6)
        return {"d_true": sys_off.d * (1 + delta)}, delta, "(d_true - d_sheet) / d_sheet"
    raise ValueError(label)


N_CHEB = 64  # nodes of the cubic taken out of a friction_higher_order shape


def chebyshev_cubic(h, V0, R, n=N_CHEB):
    """The least-squares cubic of h over the slips V0 + R cos(theta), theta uniform (the time a sinusoid of
    velocity amplitude R spends at each slip): the Chebyshev projection on n Chebyshev nodes (exact
    discrete orthogonality; plain sums in math.fsum, so the same bits on any machine). Returns (p, rms):
    h ~ sum p_j (s - V0)^j, and the RMS of h beyond it over the nodes."""
    x = [math.cos(math.pi * (j + 0.5) / n) for j in range(n)]
    hv = [float(h(V0 + R * xj)) for xj in x]
    T = [[1.0] * n, x, [2 * xj * xj - 1 for xj in x], [4 * xj**3 - 3 * xj for xj in x]]
    c = [(1.0 if k == 0 else 2.0) / n * math.fsum(hj * Tk for hj, Tk in zip(hv, T[k])) for k in range(4)]
    a = [c[0] - c[2], c[1] - 3 * c[3], 2 * c[2], 4 * c[3]]  # in powers of x = (s - V0) / R
    p = [a[j] / R**j for j in range(4)]
    res = [hj - (c[0] + c[1] * T[1][j] + c[2] * T[2][j] + c[3] * T[3][j]) for j, hj in enumerate(hv)]
    return p, math.sqrt(math.fsum(r * r for r in res) / n)


def best_cubic(sys_on, on, n):
    """(effect-free system with the least-squares cubic friction over the recording's slips, RMS of the
    true friction beyond that cubic, RMS of the added shape): what a refit of alpha, beta, gamma and the
    static offset reaches at best. The slips are the recording's samples (weighted by time); the normal
    equations are summed exactly (math.fsum) and solved by plain elimination, so the refitted motion does
    not carry a CPU's LAPACK bits."""
    s = sys_on.V0 - on.y[1][1: 2 * n + 1: 2]
    h = float(np.abs(s - sys_on.V0).max())
    x = [(float(si) - sys_on.V0) / h for si in s]
    F = [sys_on.kinetic(float(si)) for si in s]
    G = [[math.fsum(xi ** (i + j) for xi in x) for j in range(4)] + [math.fsum(f * xi ** i for f, xi in zip(F, x))]
         for i in range(4)]
    for c in range(4):
        piv = max(range(c, 4), key=lambda r: abs(G[r][c]))
        G[c], G[piv] = G[piv], G[c]
        for r in range(4):
            if r != c:
                f = G[r][c] / G[c][c]
                G[r] = [a - f * b for a, b in zip(G[r], G[c])]
    a = [G[i][4] / G[i][i] for i in range(4)]  # F ~ sum a_j ((s - V0) / h)^j
    beyond = math.sqrt(math.fsum((f - sum(a[j] * xi ** j for j in range(4))) ** 2 for f, xi in zip(F, x)) / len(x))
    added = math.sqrt(math.fsum(sys_on.friction_extra_force(float(si)) ** 2 for si in s) / len(s))
    fitted = replace(sys_on, F0=a[0], F1=a[1] / h, F2=2 * a[2] / h ** 2, F3=6 * a[3] / h ** 3,
                     friction_extra=None, _extra_cache={})
    return fitted, beyond, added


def _stats(res, t_rec0, n_rec):
    X = res.y[0][1 : 2 * n_rec + 1 : 2]
    lo, hi = np.percentile(X, [0.5, 99.5])
    imp = [i for i in res.impacts if i[0] >= t_rec0]
    n_imp = len(imp) + len([c for c in res.contacts if c[0] >= t_rec0])
    stick = sum(max(0.0, b - max(a, t_rec0)) for a, b in res.sticks if b > t_rec0)
    return {"amplitude_m": (hi - lo) / 2, "mean_m": float(X.mean()), "impacts_per_s": n_imp / DURATION,
            "stick_fraction": stick / DURATION,
            "median_impact_speed_m_per_s": float(np.median([i[2] for i in imp])) if imp else None}


def clean_signals(res, n):
    """Noise-free displacement X(t_i) and the acceleration averaged over each sample interval
    [t_i - dt/2, t_i + dt/2], (V(t_i + dt/2) - V(t_i - dt/2)) / dt: an impact is a pulse of area = its velocity jump."""
    X = res.y[0][1 : 2 * n + 1 : 2]
    V = res.y[1]
    return X, (V[2 : 2 * n + 2 : 2] - V[0 : 2 * n : 2]) * FS


def _queries(t_pre, n):
    # k = 2i: the sample t_i; k = 2i +- 1: half a sample either side (velocities for the accelerometer)
    return t_pre + np.arange(-1, 2 * n + 1) / (2 * FS)


def _run(sys_, y0, t_pre, n, no_stick):
    q = _queries(t_pre, n)
    return simulate(sys_, y0, q[-1] + 1e-6, q, raise_on_stick=no_stick)  # res.y[:, k + 1]: the state at query k


def generate(seed, runs=None):
    """(sheet, truth, time, signal column name, signal) of one recording. `runs`, a dict, receives the
    final draw's simulation ("on", its queries from "t_pre" s before the recording), its system ("sys_on"),
    statistics ("st_on") and initial state ("y0"), for tests and tests/blind_friction_premise.py."""
    level, label = plan(seed)
    rng = np.random.default_rng([seed, 20261212])
    n = int(round(DURATION * FS))
    last_err = None
    rejected = []
    scale = 1.0  # widened by 35 % after each draw that was not visible (not after a rejected one)
    for attempt in range(MAX_ATTEMPTS):
        base = draw_base(rng, label)
        sys_off = build(base)
        x0, om = base["x0"], sys_off.omega
        amp0 = base["A1"] * _u(rng, 0.55, 1.05)
        ph = _u(rng, 0, 2 * math.pi)
        y0 = [x0 * (1 + amp0 * math.cos(ph)), -x0 * om * amp0 * math.sin(ph),
              _u(rng, -0.45, 0.45) * sys_off.d, 0.0]
        t_pre = _u(rng, 3.0, 5.0)
        no_stick = label != "stick_slip"
        try:
            off = _run(sys_off, y0, t_pre, n, no_stick=no_stick)
            st_off = _stats(off, t_pre, n)
            if base.get("rm") and (st_off["impacts_per_s"] < MIN_IMPACT_RATE
                                   or st_off["amplitude_m"] < MIN_AMPLITUDE_D0 * base["d0"] * x0):
                raise Diverged("quenched: too few impacts or too small an amplitude")
            effect, strength, strength_def = ({}, 0.0, "") if label == "none" else draw_effect(
                rng, label, base, sys_off, st_off["median_impact_speed_m_per_s"] or 1.0,
                st_off["amplitude_m"] / x0, scale)
            d_true = effect.pop("d_true", None)
            sys_on = build(base, effect, d_true)
            if label == "none":
                on, st_on = off, st_off
            else:
                on = _run(sys_on, y0, t_pre, n, no_stick=no_stick)
                st_on = _stats(on, t_pre, n)
                if sys_on.m > 0 and (st_on["impacts_per_s"] < MIN_IMPACT_RATE
                                     or st_on["amplitude_m"] < MIN_AMPLITUDE_D0 * base["d0"] * x0):
                    raise Diverged("quenched by the effect")
            vis = visibility(sys_on, sys_off, on, st_on, st_off, t_pre, label, no_stick, level)
            if label == "friction_higher_order":
                # judged against what a refit reaches: the best cubic over the recording's slips
                s_rec = sys_on.V0 - on.y[1][1: 2 * n + 1: 2]
                if min(sys_on.kinetic(float(si)) for si in s_rec) <= 0:
                    raise Diverged("kinetic friction not positive at the slips visited")
                ref, beyond, added = best_cubic(sys_on, on, n)
                st_ref = _stats(_run(ref, y0, t_pre, n, no_stick=False), t_pre, n)
                vis_off = vis
                vis = visibility(sys_on, sys_off, on, st_on, st_off, t_pre, label, no_stick, level,
                                 reference=(ref, st_ref))
                beyond_cubic = {"rms_over_F0": beyond / sys_on.F0, "added_rms_over_F0": added / sys_on.F0,
                                "best_cubic_over_truth": {k: getattr(ref, k) / getattr(sys_on, k)
                                                          for k in ("F0", "F1", "F2", "F3")},
                                "min_kinetic_over_F0": min(sys_on.kinetic(float(si)) for si in s_rec) / sys_on.F0,
                                "stats_best_cubic": st_ref}
        except (Sticks, Diverged) as exc:
            last_err = f"attempt {attempt}: {type(exc).__name__}: {exc}"
            rejected.append(last_err)
            continue
        # friction_higher_order: visible against the best cubic AND against the truth's own cubic (both are
        # cubics a refit may reach; the least-squares one in the force need not be the closest in the motion)
        if label == "none" or (vis["visible"] and (label != "friction_higher_order" or vis_off["visible"])):
            break
        scale += 0.35
        bad = vis if not vis["visible"] else vis_off
        last_err = (f"attempt {attempt}: not visible" + (" against the effect-free system " if bad is not vis else " ")
                    + json.dumps({k: round(float(v), 4) for k, v in bad.items() if k not in ("thresholds", "visible", "against")}))
        rejected.append(last_err)
    else:
        raise RuntimeError(f"seed {seed} ({label}): no valid draw in {MAX_ATTEMPTS} attempts; last: {last_err}")
    if runs is not None:
        runs.update(on=on, t_pre=t_pre, sys_on=sys_on, st_on=st_on, y0=y0)
    sensor = "acceleration" if rng.uniform() < 1 / 3 else "displacement"
    t = np.arange(n) / FS
    X, acc = clean_signals(on, n)
    clean = X if sensor == "displacement" else acc
    amp_x = st_on["amplitude_m"]
    amp = amp_x if sensor == "displacement" else amp_x * sys_on.omega**2
    signal, noise = add_noise(rng, clean, amp, level, sensor)
    sheet = {"primary_mass_kg": base["M"], "spring_stiffness_N_per_m": base["k"], "static_offset_m": x0,
             "belt_speed_m_per_s": sys_on.V0}
    fr_err = {k: _u(rng, -0.1, 0.1) for k in ("alpha", "beta", "gamma")}
    sheet["friction"] = {k: base[k] * (1 + fr_err[k]) for k in ("alpha", "beta", "gamma")}
    if base.get("rm"):
        sheet.update({"secondary_mass_kg": base["rm"] * base["M"], "clearance_m": 2 * base["d0"] * x0,
                      "restitution": base["chi"]})
    else:
        sheet["secondary_mass_kg"] = 0.0
    sheet["source"] = f"blind catalogue (tests/blind_catalogue.py), seed {seed}"
    truth = {"id": rec_id(seed), "seed": seed, "half": "tune" if seed % 2 == 0 else "holdout", "label": label,
             "strength": strength, "strength_definition": strength_def, "attempts": attempt + 1, "rejected": rejected,
             "sensor": sensor, "rig": base["rig"], "nondim": {k: base[k] for k in
                                                              ("alpha", "beta", "gamma", "v_belt", "A1", "rm", "chi", "d0") if k in base},
             "true": {"M": sys_on.M, "k": sys_on.k, "F0": sys_on.F0, "x0": sys_on.x0, "V0": sys_on.V0,
                      "F1": sys_on.F1, "F2": sys_on.F2, "F3": sys_on.F3, "m": sys_on.m, "d": sys_on.d,
                      "e": sys_on.e, "spring": sys_on.spring, "friction_extra": sys_on.friction_extra,
                      "restitution": sys_on.restitution, "drag": sys_on.drag, "contact": sys_on.contact,
                      "static": sys_on.static},
             "sheet_friction_error": fr_err, "start": {"y0": y0, "pre_roll_s": t_pre},
             "noise": noise, "stats_effect_on": st_on, "stats_effect_off": st_off, "visibility": vis}
    if label == "friction_higher_order":
        truth["visibility_effect_off"] = vis_off  # against the sheet's model (the truth's cubic): not the criterion
        truth["beyond_best_cubic"] = beyond_cubic
    return sheet, truth, t, ("displacement_m" if sensor == "displacement" else "acceleration_m_per_s2"), signal


# Labels whose short-span difference is taken with the reference restarted from the true state after every
# impact. A friction law's imprint between impacts is small, and from one common start impacting motion
# amplifies it (the reference's impacts come a little earlier or later, and every later flight differs):
# measured on the spent held-out halves' friction_higher_order recordings drawn before 2026-12-25, eight
# judged 1.0-9.7 sigma from one start were 0.12-0.78 sigma restarted at each impact, and the refitted
# weak form with the TRUE added shape as its one extra column gained 0-12 % on them (Delta BIC -4 to 8 on
# displacement recordings): what a model restarted at each impact cannot absorb is the effect's evidence.
RESTARTED_AT_IMPACTS = ("friction_higher_order",)


def restarted_at_impacts(sys_on, sys_off, y_start, tq, impacts, no_stick):
    """X of sys_off at the times tq (from 0), restarted from sys_on's state just after each of sys_on's
    impacts (`impacts`: its simulate's list, times first) and at tq[0] from y_start."""
    edges = [0.0] + [float(i[0]) for i in impacts if 0.0 < i[0] < tq[-1]] + [float(tq[-1]) + 1e-9]
    out = np.empty(len(tq))
    for t0, t1 in zip(edges[:-1], edges[1:]):
        sel = (tq >= t0) & (tq < t1) if t0 == 0.0 else (tq > t0) & (tq < t1)  # (the last edge lies past tq[-1])
        if not sel.any():
            continue
        y0 = y_start if t0 == 0.0 else simulate(sys_on, y_start, t0 + 1e-7, [t0 + 1e-7], raise_on_stick=no_stick).y[:, 0]
        t_from = 0.0 if t0 == 0.0 else t0 + 1e-7
        out[sel] = simulate(sys_off, y0, float(tq[sel][-1]) - t_from + 1e-9, tq[sel] - t_from, raise_on_stick=False).y[0]
    return out


def visibility(sys_on, sys_off, on, st_on, st_off, t_pre, label, no_stick, level, reference=None):
    """Effect on vs off, noise-free. short: from the SAME state at the recording's start, RMS difference of X
    over 3 periods, in units of this recording's noise sigma (level x amplitude) (a common start keeps the
    sensitivity of impacting motion out of it; for RESTARTED_AT_IMPACTS labels the reference also starts
    again from the true state after every impact);
    stats: amplitude, mean, impact rate over the recording from the same initial state.
    reference = (system, its stats over the recording from the same initial state): judged against that
    system instead of the effect-free one (sys_off, st_off unused), a REFITTED one (best_cubic for
    friction_higher_order), whose static offset is fitted: a constant shift of X is no evidence, so the
    short-span difference has its mean taken out and the mean's shift is reported but not counted. (Its
    refitted F0 need not be the truth's F(V0); the offset that F0 implies is not the motion's mean, which
    a least-squares friction already matches, so nothing is added to the mean's shift.)"""
    amp = st_on["amplitude_m"]
    if label == "none":
        return {"visible": True, "criterion": "clean"}
    fitted_offset = reference is not None
    if fitted_offset:
        sys_off, st_off = reference
    T = 2 * math.pi / sys_on.omega
    y_start = on.y[:, 1].copy()
    if label == "clearance_asymmetry":  # a state inside the narrower clearance
        half = 0.999 * min(sys_on.d, sys_off.d) / 2
        y_start[2] = min(max(y_start[2], -half), half)
    tq = np.linspace(0, 3 * T, 600)
    try:
        run_on = simulate(sys_on, y_start, tq[-1] + 1e-9, tq, raise_on_stick=no_stick)
        a = run_on.y[0]
        if label in RESTARTED_AT_IMPACTS:
            b = restarted_at_impacts(sys_on, sys_off, y_start, tq, run_on.impacts, no_stick)
        else:
            b = simulate(sys_off, y_start, tq[-1] + 1e-9, tq, raise_on_stick=False).y[0]
        diff = a - b
        if fitted_offset:
            diff = diff - np.mean(diff)
        short = float(np.sqrt(np.mean(diff ** 2)) / (level * amp))
    except (Sticks, Diverged):
        short = float("nan")
    d_amp = abs(st_on["amplitude_m"] - st_off["amplitude_m"]) / st_off["amplitude_m"]
    d_mean = abs(st_on["mean_m"] - st_off["mean_m"]) / amp
    d_rate = (abs(st_on["impacts_per_s"] - st_off["impacts_per_s"]) / st_off["impacts_per_s"]
              if st_off["impacts_per_s"] > 0 else 0.0)
    ok = (short > VIS_SHORT) or d_amp > VIS_AMPLITUDE or (d_mean > VIS_MEAN and not fitted_offset) or d_rate > VIS_RATE
    if label == "stick_slip":
        ok = ok and st_on["stick_fraction"] > VIS_STICK
    out = {"visible": bool(ok), "short_rms_over_noise_sigma": short, "amplitude_change": d_amp,
           "mean_shift_over_amplitude": d_mean, "impact_rate_change": d_rate,
           "stick_fraction": st_on["stick_fraction"],
           "thresholds": {"short": VIS_SHORT, "amplitude": VIS_AMPLITUDE, "mean": VIS_MEAN, "rate": VIS_RATE,
                          "stick": VIS_STICK}}
    if label in RESTARTED_AT_IMPACTS:
        out["short_restarted_at_impacts"] = True
    if fitted_offset:
        out["against"] = "refitted reference (offset fitted: short-span mean taken out, mean shift not counted)"
    return out


def add_noise(rng, clean, amp, level, sensor):
    n = len(clean)
    sigma = level * amp
    kind = str(rng.choice(["white", "white", "ar1", "lowpass"]))
    w = rng.standard_normal(n)
    spec = {"level": level, "amplitude": amp, "sigma": sigma, "kind": kind,
            "units": "m" if sensor == "displacement" else "m/s^2"}
    if kind == "ar1":
        phi = _u(rng, 0.6, 0.95)
        w = lfilter([1.0], [1.0, -phi], w)
        spec["phi"] = phi
    elif kind == "lowpass":
        fc = _u(rng, 40.0, 300.0)
        b, a = butter(2, fc / (FS / 2))
        w = lfilter(b, a, w)
        spec["cutoff_hz"] = fc
    w = w / w.std() * sigma
    t = np.arange(n) / FS
    D = _u(rng, 0.01, 0.05) * amp  # slow drift: a ramp and a slow sine, largest excursion D
    P = _u(rng, 15.0, 60.0)
    drift = _u(rng, -1, 1) * (2 * t / t[-1] - 1) + _u(rng, -1, 1) * np.sin(2 * np.pi * t / P + _u(rng, 0, 6.3))
    drift = D * drift / max(np.abs(drift).max(), 1e-12)
    spec["drift"] = {"max_m_or_m_per_s2": D, "sine_period_s": P}
    x = clean + w + drift
    n_spk = int(rng.integers(2, 7))
    pos = np.sort(rng.choice(np.arange(10, n - 10), n_spk, replace=False))
    spikes = []
    for p_ in pos:
        width = 1 if rng.uniform() < 0.7 else 2
        s = float(rng.choice([-1.0, 1.0])) * 0.15 * amp
        x[p_ : p_ + width] += s
        spikes.append({"index": int(p_), "width": width, "size": s})
    spec["spikes"] = spikes
    if rng.uniform() < 0.3:
        bits = int(rng.choice([10, 11, 12]))
        lo, hi = x.min(), x.max()
        span = (hi - lo) * 1.2
        q = span / 2**bits
        x = np.round(x / q) * q
        spec["quantization"] = {"bits": bits, "step": q}
    return x, spec


def rec_id(seed):
    return f"bc{seed:03d}"


def write(out: Path, seed):
    t0 = time.perf_counter()
    sheet, truth, t, col, x = generate(seed)
    rid = rec_id(seed)
    truth["generation_s"] = time.perf_counter() - t0
    with open(out / f"{rid}.csv", "w") as f:
        f.write(f"time_s,{col}\n")
        f.write("\n".join(f"{a:.7f},{b:.10e}" for a, b in zip(t, x)))
        f.write("\n")
    (out / f"{rid}.json").write_text(json.dumps(sheet, indent=1) + "\n")
    (out / "truth" / f"{rid}.json").write_text(json.dumps(truth, indent=1) + "\n")
    return rid, truth["label"], truth["noise"]["level"], truth["generation_s"]


def write_for_test(folder: Path, seed, runs=None):
    """One recording written as a test reads it: (csv path, rig sheet path, sheet, truth, time); `runs`
    receives the final draw's simulation as for `generate`."""
    sheet, truth, t, col, signal = generate(seed, runs=runs)
    csv, rig = Path(folder) / f"{rec_id(seed)}.csv", Path(folder) / f"{rec_id(seed)}.json"
    np.savetxt(csv, np.column_stack([t, signal]), delimiter=",", header=f"time_s,{col}", comments="", fmt="%.10e")
    rig.write_text(json.dumps(sheet))
    return csv, rig, sheet, truth, t


def summary(out: Path):
    """Counts over the truth files of a catalogue folder (what was drawn), as text."""
    from collections import Counter
    tr = [json.loads(p.read_text()) for p in sorted((out / "truth").glob("*.json"))]
    lines = [f"{len(tr)} recordings in {out}"]
    for key, f in (("label", lambda t: t["label"]), ("noise level", lambda t: t["noise"]["level"]),
                   ("noise kind", lambda t: t["noise"]["kind"]), ("sensor", lambda t: t["sensor"]),
                   ("rig", lambda t: t["rig"]), ("damper", lambda t: t["true"]["m"] > 0),
                   ("quantized", lambda t: "quantization" in t["noise"]), ("attempts", lambda t: t["attempts"])):
        lines.append(f"{key}: " + ", ".join(f"{k}: {v}" for k, v in sorted(Counter(map(f, tr)).items(), key=str)))
    gen = [t.get("generation_s", 0) for t in tr]
    lines.append(f"generation: {sum(gen):.0f} s in all, median {sorted(gen)[len(gen) // 2]:.1f} s")
    for lab in EFFECTS:
        st = sorted(t["strength"] for t in tr if t["label"] == lab)
        if st:
            lines.append(f"  {lab}: strengths " + ", ".join(f"{v:.3g}" for v in st))
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, help="folder for <id>.csv, <id>.json and truth/<id>.json")
    ap.add_argument("--half", choices=["tune", "holdout", "all"], default="all")
    ap.add_argument("--subset", type=int, default=None, help="only the first N recordings of the half")
    ap.add_argument("--first-seed", type=int, default=0,
                    help=f"seeds from this one (a multiple of {2 * PER_HALF}; default 0)")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--summary", action="store_true", help="only print what the truth files in --out hold")
    a = ap.parse_args(argv)
    out = Path(a.out)
    if a.summary:
        print(summary(out))
        return 0
    (out / "truth").mkdir(parents=True, exist_ok=True)
    todo = list(seeds(a.half, a.first_seed))[: a.subset]
    t0 = time.perf_counter()
    if a.jobs > 1:
        from multiprocessing import Pool
        from functools import partial
        with Pool(a.jobs) as pool:
            rows = pool.map(partial(write, out), todo, chunksize=1)
    else:
        rows = []
        for s in todo:
            rows.append(write(out, s))
            print(f"{rows[-1][0]}: {rows[-1][3]:.1f} s", file=sys.stderr, flush=True)
    print(f"wrote {len(rows)} recordings to {out} in {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
