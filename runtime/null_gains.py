"""A candidate's gain on the null model's replicates: what its fit takes off clean recordings like this one.

The naming rules (runtime/verdict.score_candidate) ask an effect for a misfit above what clean recordings
of the blind catalogue's tune halves show, or for a gain none of their candidates reach: limits set by the
worst clean recording of all, at every noise level and rig. A recording whose own replicates (the
calibrated baseline simulated like it, noised with its measured noise and calibrated the same way:
runtime/null_model.calibrated_replicates) let the same candidate gain next to nothing carries its own,
lower limit. A candidate that passes every rule but that misfit gate (`near_miss`) is refitted on each
replicate; it is named when its gain, fitted and held out, exceeds NULL_GAIN_FACTOR x the most it gains
on any replicate plus NULL_GAIN_MARGIN. Only where impacts are mostly seen (verdict.impacts_mostly_seen),
as for the other rules that lower the bar there: with impacts hidden in the noise, which of them a
replicate hides depends on the simulation it is made from (the null model's choice of friction law and
damper, which flips on small changes: tune bc2102), and its flights cross other impacts than the
recording's. And only on displacement recordings: an accelerometer's replicates (the simulated
acceleration averaged over each sample, the measured noise added) do not gain what its clean recordings
gain (below). The replicates cost about one calibration each, so they are made only for a near miss.
"""
from __future__ import annotations

from .verdict import DELTA_BIC, MIN_EXPLAINED, MIN_GAIN, impacts_lost, impacts_mostly_seen, score_candidate

# Chosen on the blind catalogue's two tune halves (seeds 0-124 and 2016-2140 even) only, methods of 4471bfb:
# every recording with a near miss refitted on its 3 replicates. With impacts mostly seen, three true effects
# gain 11-24 % (fitted and held out) against at most 1.5 % on their replicates (bc012's drag, bc044's
# restitution curve, bc068's clearance: named by this rule), and a near miss of a right verdict's rival
# (bc032's, bc2076's clearance, 23 % against 0-0.5 %) stays behind it; no clean recording there has a near
# miss. The factor keeps the closest clean one (bc2018, 78 % of impacts seen, just short of the gate: a
# friction law 12 % against 4 %) unnamed. Without the mostly-seen gate a clean recording at 1 % noise (bc112,
# 51 % of impacts above it: a friction law 31 % against 0) and a wrong clearance (bc2084, 44 %: a
# restitution curve 17 % against 1.5 %) were named. Accelerometers: the tune half's clean accelerometer
# recordings without a damper (bc036, bc074, bc076) gain 12-22 % with a spring law against at most 0.3 %, 0.4 %
# and 9 % on their replicates (two of the three would be named), and the held-out half 5293-5417, scored once
# with the rule on both sensors (68acf08), had its one false alarm there: a clean accelerometer (bc5313, every
# impact seen) named a restitution curve, 23 % where its replicates gain nothing (read after scoring).
NULL_GAIN_FACTOR = 3.0
NULL_GAIN_MARGIN = 0.05
# effects with rules of their own: a contact by its impacts' shape, sticking by the belt speed it fits,
# the track's friction on rigs without a damper (runtime/verdict.py)
OWN_RULES = ("contact_compliance", "stick_slip", "track_friction")


def held_gain(c) -> float:
    """The smaller of a scored candidate's RMS gain fitted and held out (0 when not applicable)."""
    return float(min(c["gain"], c["cv_gain"])) if c.get("applicable") else 0.0


def near_miss(c) -> bool:
    """A scored candidate the naming rules turned down though it passes Delta BIC, the RMS gain (fitted and
    held out above MIN_GAIN) and the share of the excess explained: only a misfit gate stood in its way."""
    return bool(c.get("applicable") and not c.get("accepted") and c["effect"] not in OWN_RULES
                and c["delta_bic"] > DELTA_BIC and held_gain(c) > MIN_GAIN and c["explained"] > MIN_EXPLAINED)


def null_gains(ctx, eid) -> list:
    """The candidate's held_gain on each replicate the pipeline could calibrate."""
    from .candidates import FITTERS
    from .null_model import calibrated_replicates

    out = []
    for c, _status, _law, _note in calibrated_replicates(ctx):
        if c is not None:
            out.append(held_gain(score_candidate(c, eid, FITTERS[eid](c))))
    return out


def threshold(gains) -> float:
    """The held gain a candidate must exceed, given its gains on the replicates."""
    return NULL_GAIN_FACTOR * max(max(gains), 0.0) + NULL_GAIN_MARGIN


def name_against_null(ctx, cands, log=lambda m: None) -> None:
    """Accept each near miss whose held gain exceeds its replicates' threshold (in place: `accepted`, and
    `null_gains` with the replicates' gains, the threshold and its own held gain, for every near miss asked)."""
    if ctx.rec.displacement is None or not impacts_mostly_seen(ctx) or impacts_lost(ctx.visibility):
        return  # (impacts_mostly_seen is False with a noise level that is only a lower bound, or no damper)
    for c in cands:
        if not near_miss(c):
            continue
        gains, held = null_gains(ctx, c["effect"]), held_gain(c)
        if not gains:  # said, not skipped: the near miss stays unnamed for want of a floor
            why = [n for _c, _s, _l, n in (ctx.null_contexts or []) if n]
            c["null_gains"] = {"replicates": [], "threshold": None, "held_gain": held, "named_by_it": False,
                               "note": "no replicate could be calibrated: " + "; ".join(why)}
            continue
        need = threshold(gains)
        named = held > need
        c["null_gains"] = {"replicates": gains, "threshold": need, "held_gain": held, "named_by_it": named}
        log(f"  {c['effect']}: held-out gain {held * 100:.1f} % against {max(gains) * 100:.1f} % at most "
            f"on {len(gains)} replicates" + ("  accepted" if named else ""))
        if named:
            c["accepted"] = True
