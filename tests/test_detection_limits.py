"""Detection limits mean what the verdict does: the chi^2 an effect must take off its group before it is named
(runtime/verdict.naming_chi2), and the blind catalogue's truth in the candidates' units (tests/blind_limits.py)."""
import math

import numpy as np
import pytest

from blind_limits import limit_check, true_in_limit_units

from impactdamper.runtime import verdict as V


@pytest.mark.parametrize("m1,limit,n", [(1.05, 2.5, 3000), (1.6, 1.85, 400), (0.9, 1.05, 800), (3.0, 2.5, 2000)])
def test_naming_chi2_is_where_the_last_rule_is_just_met(m1, limit, n):
    """With the group's misfit before the effect m_b^2 = m1^2 + chi2 / n: at naming_chi2 every rule of
    score_candidate holds (one of them just), and 2 % below it one fails."""
    k, n_tot = 3, n

    def rules(chi2):
        mb = math.sqrt(m1**2 + chi2 / n)
        gain = 1 - m1 / mb
        bic = chi2 - k * math.log(n_tot)
        explained = (mb**2 - m1**2) / max(mb**2 - 1, 1e-12)
        misfit_ok = mb > limit or gain > V.STRONG_GAIN
        return bic > V.DELTA_BIC and gain > V.MIN_GAIN and misfit_ok and explained > V.MIN_EXPLAINED

    c = V.naming_chi2(k, n_tot, n, m1, limit)
    assert rules(c * 1.02)
    assert not rules(c * 0.98)


def test_spring_truth_in_the_candidates_units_is_the_part_beyond_a_stiffness():
    """k (q x^2 / L) over a harmonic x = a sin(theta) about equilibrium: a constant k q a^2 / 2L plus
    -k q a^2 cos(2 theta) / 2L, which no stiffness takes up: an even law of RMS k q a^2 / (2 sqrt(2) L),
    units k x0, and no odd part."""
    k, F0, a, L, q = 760.0, 7.6, 0.02, 0.025, 0.08
    x0 = F0 / k
    truth = {"label": "spring_nonlinearity",
             "true": {"M": 0.56, "k": k, "F0": F0, "V0": 0.3, "F1": 0.0, "F2": 0.0, "F3": 0.0,
                      "spring": {"form": "quad_quartic", "q": q, "r": 0.0, "L": L}},
             "stats_effect_on": {"mean_m": x0, "amplitude_m": a}}
    parts, _ = true_in_limit_units(truth)
    even, odd = parts["rms_force, even law (units k x0)"], parts["rms_force, odd law (units k x0)"]
    assert even == pytest.approx(q * a**2 / (2 * math.sqrt(2) * L * x0), rel=1e-3)
    assert odd < 1e-9 * even
    # revealable when either part exceeds its own limit
    limits = {"rms_force, even law (units k x0)": 1.01 * even, "rms_force, odd law (units k x0)": 1e-12}
    assert limit_check(truth, limits)["above"]
    limits["rms_force, even law (units k x0)"] = 0.99 * even
    assert not limit_check(truth, limits)["above"]
    assert limit_check(truth, {"not determinable": "impacts lost"})["not_determinable"]


def test_friction_truth_beyond_the_cubic_vanishes_for_a_cubic():
    """A friction departure that is itself a polynomial of degree 3 about V0 is all taken up by the baseline's
    cubic: tanh(s / w) with w much larger than the slip range is nearly linear, so its remainder is tiny
    against its size (a check of the projection, not of the catalogue)."""
    base = {"M": 0.56, "k": 760.0, "F0": 7.6, "V0": 0.3, "F1": 0.0, "F2": 0.0, "F3": 0.0}
    stats = {"mean_m": 0.01, "amplitude_m": 0.02}
    wide = {"label": "friction_higher_order", "stats_effect_on": stats,
            "true": dict(base, friction_extra={"form": "tanh_coulomb", "w": 50.0, "eps": 0.05, "norm": 1.0})}
    narrow = {"label": "friction_higher_order", "stats_effect_on": stats,
              "true": dict(base, friction_extra={"form": "stribeck_exp", "w": 0.1, "eps": 0.05, "norm": 1.0})}
    assert max(true_in_limit_units(wide)[0].values()) < 1e-6
    assert max(true_in_limit_units(narrow)[0].values()) > 1e-3


def test_with_the_impacts_lost_every_effect_of_the_dampers_limit_is_not_determinable():
    """Most of the model's impact momentum below the noise: the limit of each damper effect is said to be
    not determinable, whether its candidate could be fitted or, no impact law being left, not; the stick
    phases and the track's friction are evidence of their own and get none."""
    from impactdamper.runtime.diagnose import lost_in_noise

    vis = {"impacts": 80, "visible": 5, "visible_fraction": 0.06, "visible_momentum_fraction": 0.13,
           "median_z": 1.3, "detected": 0, "model": "friction from the rig sheet, damper from the rig sheet"}
    cands = [{"effect": "spring_nonlinearity", "applicable": True},
             {"effect": "restitution_velocity", "applicable": False, "note": "no impact law"},
             {"effect": "stick_slip", "applicable": False}, {"effect": "track_friction", "applicable": False}]
    out = {"verdict": {}, "baseline": {"impact_visibility": vis}, "candidates": cands, "detection_limits": {}}
    lost_in_noise(out)
    assert set(out["detection_limits"]) == {"spring_nonlinearity", "restitution_velocity"}
    assert all("not determinable" in v for v in out["detection_limits"].values())
    assert out["verdict"]["detection_limits"] == out["detection_limits"]
    # with the impacts above the noise, nothing is said for them
    out = {"verdict": {}, "baseline": {"impact_visibility": dict(vis, visible_momentum_fraction=0.9)},
           "candidates": cands, "detection_limits": {}}
    lost_in_noise(out)
    assert out["detection_limits"] == {}
