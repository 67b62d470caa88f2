"""A blind recording's true effect in the units of diagnose's detection limit for it, from the truth file.

The issue's proof asks that a miss come with a detection limit above the true strength. The catalogue draws
each effect's strength in its own terms (docs/blind_catalogue_design.md); diagnose states its limits in its
candidates' terms. This module converts the truth, using the blind simulator's force laws (tests/blind_sim.py,
not runtime/), into the candidate's quantity:

- spring_nonlinearity, friction_higher_order: the RMS over the motion (units F(V0) = k x0) of the true law's
  departure that the baseline's own terms cannot take up (a constant and a stiffness; the cubic friction
  about V0), as the candidates' `rms_force (units k x0)` measures it, split into its even and odd parts about
  the motion's centre against the candidates' per-parity limits. The motion is taken as harmonic with the
  effect-on recording's amplitude and mean (truth `stats_effect_on`).
- restitution_velocity: the slope (per m/s) of the true e(v) fitted as a line over 0.5-1.5 x the median impact
  speed, against the candidate's `chi1 (per m/s)`.
- clearance_asymmetry: |d_true / d_sheet - 1| against `clearance_over_sheet` (a limit on that ratio's
  departure from 1).
- contact_compliance: the contact duration (s) against `Tc_s`.
- secondary_friction: the Coulomb coefficient mu against `mu`; a viscous drag c / (m omega) times m / M
  against `c_drag (free flight)` (units k / omega).
- stick_slip: none (the candidate has no strength to be limited: it finds stick phases or not).
"""
from __future__ import annotations

import math

import numpy as np

from blind_sim import System

PHASES = np.linspace(0.0, 2 * math.pi, 720, endpoint=False)


def _system(tr):
    keys = ("M", "k", "F0", "V0", "F1", "F2", "F3", "m", "d", "e", "spring", "friction_extra")
    return System(**{k: tr[k] for k in keys if k in tr})


def _rms_beyond(values, basis):
    """RMS of `values` less their least-squares part in the span of `basis` (columns)."""
    c, *_ = np.linalg.lstsq(basis, values, rcond=None)
    return float(np.sqrt(np.mean((values - basis @ c) ** 2)))


def _by_parity(plus, minus, y, what, degree=1):
    """The law's even and odd parts about the motion's centre (values at +y and -y), each less what the
    baseline's own powers of y up to `degree` take up: {key: RMS} for the candidates' per-parity limits
    (runtime/candidate_forms.py: an even law of the motion is far less visible than an odd one)."""
    even, odd = (plus + minus) / 2, (plus - minus) / 2
    parts = {"rms_force, even law (units k x0)": _rms_beyond(even, np.column_stack([y**j for j in range(0, degree + 1, 2)])),
             "rms_force, odd law (units k x0)": _rms_beyond(odd, np.column_stack([y**j for j in range(1, degree + 1, 2)]))}
    return parts, what


def true_in_limit_units(truth):
    """(detection-limit key, true value in its units, what the value is) or None where none compares."""
    label, tr, stats = truth["label"], truth["true"], truth["stats_effect_on"]
    if label == "spring_nonlinearity":
        s = _system(tr)
        a = stats["amplitude_m"] * np.sin(PHASES)  # about the motion's centre
        law = lambda y: (np.array([s.spring_force(stats["mean_m"] + v) for v in y]) - s.k * (stats["mean_m"] + y)) / s.F0
        return _by_parity(law(a), law(-a), a / s.x0,
                          "RMS over the motion of the true spring law beyond a constant and a stiffness, units k x0")
    if label == "friction_higher_order":
        s = _system(tr)
        ds = stats["amplitude_m"] * math.sqrt(s.k / s.M) * np.sin(PHASES)  # the velocity over a harmonic cycle
        law = lambda y: np.array([s.friction_extra_force(s.V0 - v) for v in y]) / s.F0  # slip V0 - v
        return _by_parity(law(ds), law(-ds), ds / (s.x0 * math.sqrt(s.k / s.M)),
                          "RMS over the motion of the true friction law beyond the cubic about V0, units k x0",
                          degree=3)
    if label == "restitution_velocity":
        s = System(**{k: tr[k] for k in ("M", "k", "F0", "V0", "F1", "F2", "F3", "m", "d", "e")},
                   restitution=tr["restitution"])
        v_med = stats.get("median_impact_speed_m_per_s") or tr["restitution"].get("v_ref")
        if not v_med:
            return None
        v = np.linspace(0.5, 1.5, 41) * v_med
        e = np.array([s.restitution_at(x) for x in v])
        slope = float(np.polyfit(v, e, 1)[0])
        return ("chi1 (per m/s)", abs(slope), "slope of the true e(v), a line over 0.5-1.5 x the median impact speed")
    if label == "clearance_asymmetry":
        return ("clearance_over_sheet", abs(truth["strength"]), "|d_true / d_sheet - 1|")
    if label == "contact_compliance":
        return ("Tc_s", float(truth["strength"]), "contact duration at the median impact speed, s")
    if label == "secondary_friction":
        dr = tr.get("drag") or {}
        if dr.get("mu", 0) > 0:
            return ("mu", float(dr["mu"]), "Coulomb coefficient of the guide's drag")
        om = math.sqrt(tr["k"] / tr["M"])
        return ("c_drag (free flight)", float(dr["c"] / (tr["m"] * om) * tr["m"] / tr["M"]),
                "viscous drag c / (m omega) x m / M, units k / omega")
    return None


def limit_check(truth, limits):
    """For a miss: {key, true, limit, above} where the output states a limit in the truth's units; `above`
    is True when the stated limit exceeds the true value (a miss the recording could not reveal). A law
    split by parity is revealable when either part exceeds its own limit."""
    conv = true_in_limit_units(truth)
    if conv is None:
        return {"comparable": False, "why": "no strength to limit for this effect"}
    if isinstance(conv[0], dict):
        parts, what = conv
        checks = [limit_check_one(key, value, what, limits) for key, value in parts.items()]
        if not all(c["comparable"] for c in checks):
            return next(c for c in checks if not c["comparable"])
        worst = min(checks, key=lambda c: c["limit"] / max(c["true"], 1e-300))  # the most visible part
        return dict(worst, above=all(c["above"] for c in checks))
    return limit_check_one(*conv, limits)


def limit_check_one(key, value, what, limits):
    if limits and "not determinable" in limits:  # the output says no limit can be given here, and why
        return {"comparable": False, "not_determinable": True, "key": key, "true": value,
                "why": "limit not determinable"}
    lim = (limits or {}).get(key)
    if lim is None or not np.isfinite(lim):
        return {"comparable": False, "key": key, "true": value, "why": f"no limit on {key} reported"}
    return {"comparable": True, "key": key, "true": value, "limit": float(lim), "above": bool(lim > value),
            "what": what}
