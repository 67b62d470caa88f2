"""Scoring the candidates against the baseline, and the verdict (where the baseline misfits: runtime/misfit_location.py)."""
from __future__ import annotations

import math

import numpy as np

from .baseline import Ctx
from .candidates import explain
from .flight_path import path_names, rival_delta_bic
from .rivals import cannot_tell, one_or_other, rival_of, spring_or_friction
from . import null_model
from .misfit_location import sparse_residual

DELTA_BIC = 10.0  # strong evidence, with the noise known
MIN_GAIN = 0.10  # relative RMS reduction of the group the effect acts on
MIN_CV_GAIN = 0.05  # the same on data the candidate was not fitted on
# Misfit (x noise) a group must exceed before an effect may be named there or the verdict is
# `unexplained`: 10 % above the largest that the clean recordings of the blind catalogue's two tune
# halves reach (tests/blind_catalogue.py, seeds 0-124 and 2016-2140 even: 42 clean of 126; chosen there
# only), over the clean recordings that reach this rule (not those whose noise level is a lower bound or
# whose impacts are lost in the noise: decide says `none` for them first), and not below 1.1 (a misfit
# must exceed the noise). Set again when the gap search (runtime/gap_search.py) took its threshold from
# 8 to 6: largest clean displacement free_flight 2.08 (bc2054; was 2.15), impact_law 1.46 (bc2054; was
# 1.51); accelerometer free_flight 1.64 (bc108, since the sheet's friction became a prior), impact_law
# 0.64. (impact_shape: no clean recording's exceeds 0.87, its limit kept at 1.5.) impulse_shape (an accelerometer's pulses, runtime/impulse_shape.py):
# the 8 clean accelerometer recordings with isolated impacts reach 0.95 (0.61-0.95), every effect other
# than a contact 2.01 at most (a stick-slip), contacts 23-28.
MISFIT_BY_SENSOR = {
    "displacement": {"free_flight": 2.29, "impact_shape": 1.5, "impact_law": 1.60},
    "acceleration": {"free_flight": 1.81, "impulse_shape": 1.05, "impact_law": 1.1},
}
MISFIT = MISFIT_BY_SENSOR["displacement"]
# an RMS gain, fitted and held out, that names an effect even below the clean recordings' misfit limit (the
# two tune halves: clean recordings' candidates reach 0.50 at most, 0.37 where the verdict is not gated)
STRONG_GAIN = 0.6
MIN_EXPLAINED = 0.7  # share of the excess misfit an effect must remove to be named
MIN_FOUND = 0.8  # impacts found / impacts visible in the baseline's simulation, below which no free-flight law is named
# an accelerometer's impact pulse (RMS width, samples) above which the impacts are not rigid (tune halves:
# compliant contacts 1.08-2.18, every other recording's impacts 0.48 at most)
RIGID_IMPULSE_WIDTH = 0.75
AMBIGUOUS = 0.8  # a second accepted impact-law effect with more than this share of the best's Delta BIC: no name
# `unexplained` only past this many times a group's MISFIT: below it, clean recordings of the tune half
# misfit too (faint impacts the detector cannot see, flights across them), so the verdict is `none`
UNEXPLAINED = 1.0
# ... and only past this many times the misfit the baseline's own simulations show when diagnosed the
# same way (runtime/null_model.py; the largest ratio the tune half's 21 clean recordings reach is 2.69)
NULL_UNEXPLAINED = 3.0
# ... and only where features of (u, u') explain more of the free-flight residual than this many times the
# most they explain on those simulations (misfit_location.sparse_residual; null_model.structure_floor): a
# left-out force of the state is a share of order one (tune bc100's stick-slip, `unexplained` before sticking
# was named without a damper: 0.49 against its replicates' 0.011 at most; the measured sliding runs
# 0.40-0.84), noise the sparse regression's few terms over hundreds of windows (the replicates of bc100 and
# of the spent held-out bc4935, whose understated noise this rule is for: 0.002-0.011; bc4935's own 0.005)
NOISE_STRUCTURE = 3.0
# ... a comparison that holds where the simulations' residual is their noise: where features explain more
# than this share of it, the calibration itself leaves a law of the motion behind on its own simulations
# (the measured sliding runs k168Nm_v4300, k168Nm_v1100: 0.76, 0.92; k1002Nm_v4300's 0.019), and the
# share tells nothing about the recording's noise
NOISE_ONLY_STRUCTURE = 0.1


MIN_VISIBLE = 0.5  # a damper rig whose model impacts are mostly below the noise: flights cannot be rebuilt
# The RMS gain, fitted and held out, that names an impact-law effect whatever the group's misfit, on
# either sensor, where impacts are mostly seen (impacts_mostly_seen; first set where all are): 10 % above
# the largest any clean recording's impact-law candidate reached on the tune halves (0.265, bc2054's
# restitution, a displacement; 0.256, bc094's, an accelerometer). Methods of b65eaad, every visibility: clean
# 0.22 at most (bc2090), other effects' impact-law candidates 0.24 (bc122's clearance, a restitution);
# the misfit limit withheld a restitution gaining 51 % (61 % held out) with 94 % of impacts seen (the blind
# held-out half 4411-4535's bc4453: misfit 1.55, the limit 1.60)
SEEN_STRONG_GAIN = 0.3
# Where most impacts are seen (impacts_mostly_seen), a law of the free flight is named by the gain rules
# alone, whatever the group's misfit: the misfit limit above is there for flights across impacts nobody
# found, which a law of the motion takes up (clean tune recordings with fewer seen: a spring or friction
# law gains up to 35 %). With at least MOSTLY_SEEN of the baseline's simulated impacts above the noise and
# MOSTLY_SEEN of those found, the 18 clean damper recordings of the two tune halves gain 1.6 % at most
# (the smaller of fitted and held out), where the true effects' laws gain 13-96 % (three of them, bc008,
# bc2100 and bc2102, named by this rule only). Measured on every candidate refitted, methods of 37325bf;
# `make catalogue` writes the same statistic (tests/blind_flight_gains.py) to catalogue/tune-flight-gains.json.
MOSTLY_SEEN = 0.8
# ... and whose held-out gain is at least this share of its fitted one: the three tune effects named so
# kept 1.04-1.33 of it; a clean recording of the spent held-out half 3529-3653 (bc3583, every impact seen, the
# free flights misfitting 1.90 x noise) gains 56 % with a friction law fitted but 18 % held out
SEEN_FLIGHT_CV_SHARE = 0.5
# ... or fewer of them above the noise, if those carry this share of the simulated impacts' momentum: a flight
# across one of the rest changes little (tune bc2102, an accelerometer's spring law named by the rule above
# with the methods of 37325bf: now 77 % of its simulated impacts above the noise, carrying 99.9 % of the
# momentum; the only tune recording, kept diagnoses of 2b54da7, with more than 90 % of the momentum seen and
# fewer than MOSTLY_SEEN of the impacts)
SEEN_MOMENTUM = 0.99
# A contact named by the shape of a displacement recording's impacts (candidates.candidate_compliance):
# the local fits' chi^2 drop from rigid impacts to a contact of the fitted duration, with the noise's
# covariance (a likelihood ratio), on each cross-validation block with the duration fitted on the other.
# Its RMS gain cannot name it: the shape group is mostly noise away from the kinks, so a contact 2-5 x
# the noise at the kink gains about 1 % there (tune half's bc032: 0.8 %, likelihood ratio 110). The
# level: a chi^2 of one parameter exceeds 10.8 once in a thousand. Only where impacts are mostly above
# the noise (impacts_mostly_visible; first where also mostly found): windows holding impacts the noise hides look like smoothed kinks (clean tune
# recordings at 1 % noise with 17-51 % of impacts above it: 21-26 held out). On the tune halves' 69
# displacement recordings with a damper (methods of 2b534ae), where impacts are mostly seen, no clean or
# other-effect recording's held-out ratio exceeds 0; the contacts' reach 37 (bc032, 6.3 ms at 0.3 %
# noise) and 0 (bc030, 3.3 ms at 0.1 %).
CONTACT_LR = 10.8
# ... on the two halves together (their sum at least 2 x CONTACT_LR), each at least CONTACT_LR_EACH (a chi^2
# of one parameter exceeds 3.84 once in twenty): the halves' ratios of one contact differ by their impacts
# (the spent held-out contacts bc5751, 6.7 ms at 0.3 % noise: 22.6 and 8.3; bc5499, 2.2 ms: 19.6 and 9.8).
# Kept diagnoses of the tune halves and six spent held-out halves, where most impacts are above the noise:
# of about 100 recordings without a contact, one half of one reaches above 0 (the held-out bc5691, clean
# at 0.3 %: 21.6 and -0.2); every named contact's halves exceed 40 (the least: bc032, 42.6 and 53.3)
CONTACT_LR_EACH = 3.84


def shape_names_contact(lrs) -> bool:
    """A contact shown by its impacts' shape: the two held-out likelihood ratios (each half of the impacts,
    the duration fitted on the other) sum to more than 2 x CONTACT_LR, each above CONTACT_LR_EACH."""
    return bool(len(lrs) == 2 and min(lrs) > CONTACT_LR_EACH and sum(lrs) > 2 * CONTACT_LR)


def shape_and_law_name_contact(lrs, law_fit, shape_limit) -> bool:
    """A contact shown by its impacts' shape in both halves (each held-out ratio above 0, their sum above
    2 x CONTACT_LR), one of them short of CONTACT_LR_EACH, where the impact law, on its own evidence, fits a
    contact (candidates._impact_law_contact) positive by two standard errors and longer than the shortest
    the shape reveals (shape_limit, s): two signatures of one compliant contact. Kept diagnoses of the tune
    halves and twelve spent held-out halves (displacement recordings): the impact law's fit so and both
    halves above 0 only on contacts (11 of 11, ten of them named by the shape alone); the spent held-out
    bc6505 (4.8 ms at 0.1 %, read after scoring: halves 54.2 and 1.5, the impact law 4.63 +- 0.10 ms beyond
    the shape's 4.17 ms) had been named a clearance."""
    if not (len(lrs) == 2 and min(lrs) > 0 and sum(lrs) > 2 * CONTACT_LR) or not law_fit or shape_limit is None:
        return False
    tc, err = law_fit.get("Tc_s", 0.0), law_fit.get("error_s", math.nan)
    return bool(np.isfinite(err) and tc > 2 * err and tc > shape_limit)


# A stick-slip fit whose belt speed, fitted (stick_slip.candidate), is the rig sheet's to within this share:
# its stuck phases move with the belt, which neither noise nor impacts nobody found make them do. Such a
# fit is named past the gates that guard against missed impacts (impacts_lost, MIN_FOUND) and against a
# noise level that is only a lower bound, each of which protects against a law of the motion taking up
# what the flights got wrong. Kept diagnoses of the tune halves and three spent held-out halves (methods of
# 2c9c6e8): the true stick-slips' fits 0.976-1.006 x the sheet's (tune halves 0.984-1.006); every other
# recording's stick fit 0.52 x at most, or negative (clean ones -0.54 to 0.52). The measured sliding runs
# (data/stickslip, no sticking: tests/test_diagnose.py) come closer, their velocity passing slowly through
# the belt's: 1.063 (k168Nm_v4300), 0.907 (k1002Nm_v4300), 1.136 (k168Nm_v1100) x the file name's speed,
# hence 4 %, between those and the blind stick-slips' 2.4 %
STICK_BELT_AGREES = 0.04


def belt_speed_agrees(params, errors=None) -> bool:
    """A stick fit's params (stick_slip.candidate) with the belt speed fitted within STICK_BELT_AGREES of the
    rig sheet's, and measured to a standard error (errors, when given) no wider than half that window, so
    that the agreement is a measurement and not a loose fit landing near the sheet."""
    sheet, fitted = params.get("belt_speed_sheet_m_per_s"), params.get("belt_speed_m_per_s")
    if not (sheet and fitted is not None and abs(fitted / sheet - 1) <= STICK_BELT_AGREES):
        return False
    err = (errors or {}).get("belt_speed_m_per_s", 0.0)
    return bool(np.isfinite(err) and err <= 0.5 * STICK_BELT_AGREES * abs(sheet))


def sticking_confirmed(c) -> bool:
    """A stick_slip candidate whose belt speed, fitted, agrees with the rig sheet's (belt_speed_agrees)."""
    return c.get("effect") == "stick_slip" and belt_speed_agrees(c.get("params") or {}, c.get("errors") or {})


def _seen(ctx: Ctx, visible, found) -> bool:
    """A damper rig with at least `visible` of the baseline's simulated impacts above the noise and `found` of
    those detected (ctx.visibility: null_model.impact_visibility's dict, None without a simulation). Not with
    a noise level that is only a lower bound (the visibility is then overstated)."""
    if getattr(ctx.noise, "lower_bound", False) or not ctx.rec.rig.has_damper:
        return False
    v = ctx.visibility
    if not (v and v.get("impacts")):
        return False
    above = v["visible_fraction"] >= visible or v.get("visible_momentum_fraction", 0.0) >= SEEN_MOMENTUM
    return bool(above and v["detected"] >= found * v["visible"])


# free flights fitted this close to the noise cross no unseen impact (a flight across one misfits: the spent
# held-out bc6597, 15 of 222 missed, 3.2): the clean damper recordings of the tune halves and 13 spent held-out
# halves whose impacts are mostly above the noise misfit 1.04 x noise in the median (displacement; 1.20 on
# accelerometers)
SEEN_FLIGHT_MISFIT = 1.5


def impacts_mostly_seen(ctx: Ctx) -> bool:
    """A damper rig whose baseline's simulated impacts are mostly above this recording's noise and mostly
    found (null_model.impact_visibility): its free flights cross few unseen impacts. Found fewer, where the
    free flights between them misfit under SEEN_FLIGHT_MISFIT: the recording has fewer impacts than the
    baseline's simulation (a guide's drag slows the loose mass: the spent held-out bc6565, 172 impacts where
    the baseline simulates 296, every one of them found; on the verdicts kept from 15 halves 21 recordings
    with their impacts above the noise have under MOSTLY_SEEN found, one of them clean, 0.71, and 7 drags,
    8 contacts, 3 stick-slips among them)."""
    return mostly_seen_by(ctx) is not None


def mostly_seen_by(ctx: Ctx) -> str | None:
    """Why impacts_mostly_seen holds ("found", or "free flights' misfit" where fewer were found), or None."""
    if _seen(ctx, MOSTLY_SEEN, MOSTLY_SEEN):
        return "found"
    if not _seen(ctx, MOSTLY_SEEN, 0.0):
        return None
    g = ctx.groups.get("free_flight")
    return "free flights' misfit" if g is not None and g.misfit <= SEEN_FLIGHT_MISFIT else None


def impacts_mostly_visible(ctx: Ctx) -> bool:
    """impacts_mostly_seen without asking how many the detector found: for a contact named by its impacts'
    shape, whose smoothed kinks are what the detector misses (the spent held-out half 4537-4661's bc4567, a
    10 ms contact: every impact above the noise, 71 % found, held-out likelihood ratios 105 and 96). Kept
    diagnoses of the tune halves and three spent held-out halves (methods of 2c9c6e8): where at least
    MOSTLY_SEEN of the simulated impacts are above the noise, no recording but a contact's has a held-out
    ratio above 0, whatever share was found (found 0.50-0.82 there: a contact, a friction law, a stick-slip)."""
    return _seen(ctx, MOSTLY_SEEN, 0.0)


def flights_whole(ctx: Ctx) -> bool:
    """A displacement recording of a rig without a damper, its noise level measured (not a lower bound):
    no impact can cut its free flight, so a law of the motion takes up nothing a detector missed, as
    where impacts are mostly seen (impacts_mostly_seen). Not an accelerometer's: its clean recordings
    without a damper gain 12-30 % with a spring law (tune bc036, bc074, bc076, and every spent held-out
    half's; what they take up is not known), where the displacement ones gain under 5 % with any."""
    return bool(ctx.rec.displacement is not None and not ctx.rec.rig.has_damper
                and not getattr(ctx.noise, "lower_bound", False))


def impacts_lost(vis) -> bool:
    """Most of the momentum the baseline's simulated impacts exchange is in impacts below this recording's
    noise (null_model.impact_visibility): by momentum, not by count, so that a simulation chattering in
    tiny impacts does not hide the large ones a detector sees."""
    return bool(vis and vis.get("impacts") and vis["visible_momentum_fraction"] < MIN_VISIBLE)


def lost_phrase(vis) -> str:
    """What impacts_lost found, in words."""
    return (f"only {vis['visible']} of the {vis['impacts']} impacts of the baseline's simulation ({vis['model']}) "
            f"would rise above this recording's noise ({vis['visible_momentum_fraction'] * 100:.0f} % of their "
            f"momentum; median jump {vis['median_z']:.2g} x its standard error; {vis['detected']} detected)")


def units(group):
    """The units of a group's residuals (and of its RMS): an accelerometer's pulses are fitted as accelerations."""
    return "m/s^2" if group == "impulse_shape" else "m"


def misfit_limits(ctx: Ctx):
    return MISFIT_BY_SENSOR["displacement" if ctx.rec.displacement is not None else "acceleration"]


def worst_group(ctx: Ctx):
    """The group that misfits most, relative to what counts as a misfit for it."""
    lim = misfit_limits(ctx)
    return max(ctx.groups.values(), key=lambda g: g.misfit / lim[g.name])


def naming_chi2(k, n_tot, n_group, m1, limit, strong_gain=STRONG_GAIN):
    """The chi^2 an effect must take off its group to be named (score_candidate's rules), for a recording
    whose group misfits m1 x noise over n_group residuals once the effect is fitted out: Delta BIC,
    then with the group's misfit m_b^2 = m1^2 + chi2 / n_group before it, the RMS gain (1 - m1 / m_b),
    a misfit above the clean recordings' limit or a strong gain, and the share of the excess explained."""
    bic = DELTA_BIC + k * math.log(max(n_tot, 2))
    gain = n_group * m1**2 * (1 / (1 - MIN_GAIN) ** 2 - 1)
    strong = n_group * m1**2 * (1 / (1 - strong_gain) ** 2 - 1)
    misfit = min(n_group * max(limit**2 - m1**2, 0.0), strong)
    explained = n_group * MIN_EXPLAINED / (1 - MIN_EXPLAINED) * max(m1**2 - 1, 0.0)
    return max(bic, gain, misfit, explained)


def score_candidate(ctx: Ctx, eid, res) -> dict:
    """A fitter's result scored against the baseline: BIC, RMS and held-out gains, share explained."""
    groups = None if res is None else (res.get("groups") or ({res["group"].name: res["group"]}
                                                              if res.get("group") is not None else None))
    if not groups:
        why = ("no impact law: too few impacts detected to rebuild the loose mass's flights" if ctx.rec.rig.has_damper
               else "needs an impact damper on the rig sheet")
        return {"effect": eid, "applicable": False, "note": (res or {}).get("note", why)}
    # chi^2 with the noise known, per residual and scaled to the baseline's count (a candidate may
    # use another subset of flights, and must not gain by dropping residuals); summed over groups
    dchi2, n_tot = 0.0, 0.0
    for name, g in groups.items():
        g0 = ctx.groups[name]
        dchi2 += g0.n_eff * (float(np.mean(g0.z2)) - float(np.mean(g.z2)))
        n_tot += g0.n_eff
    dbic = dchi2 - res["k"] * math.log(max(n_tot, 2))
    # it must remove most of the excess misfit (above noise) of a group it acts on that misfits: the
    # one where it removes most (a guide's drag shows in the impact law, its reaction less between impacts)
    lim = misfit_limits(ctx)

    def share(nm):
        m0, m1 = ctx.groups[nm].misfit, groups[nm].misfit
        return (m0**2 - m1**2) / max(m0**2 - 1, 1e-12)

    bad = [nm for nm in groups if ctx.groups[nm].misfit > lim[nm]]
    main = max(bad, key=share) if bad else max(groups, key=lambda nm: ctx.groups[nm].misfit / lim[nm])
    if res.get("signature") in groups:  # the group where the effect itself shows; the others follow from it
        main = res["signature"]
    g, g0 = groups[main], ctx.groups[main]
    explained = share(main)
    gain = 1 - g.rms / g0.rms if g0.rms > 0 else 0.0
    # a group misfits when above what clean recordings show, or, for an effect that takes most of its
    # residual away on data it was not fitted on too, above the noise at all
    strong = min(gain, res["cv_gain"]) > STRONG_GAIN and g0.misfit > 1.0
    # where impacts are mostly seen, the impact law's modelled noise may exceed its residual's (bc2058, a
    # restitution: misfit 1.00 x noise, and the effect takes 35 % of it off, 51 % held out): a gain no
    # clean recording's impact-law candidate reaches names the effect there whatever the misfit
    # where most impacts are seen, or none can be (flights_whole), a law of the free flight needs no misfit
    # above the clean recordings', if it holds on held-out data about as well as where it was fitted
    # (SEEN_FLIGHT_CV_SHARE): the kept diagnoses of the tune halves and six spent held-out halves hold 30
    # clean displacement recordings without a damper, none with a candidate gaining 5 % (their free flights
    # misfit 0.88-1.37 x noise, one 3.9); two spent springs were left unnamed (bc5505: 11 %, 12 % held out,
    # named so; bc5755: 21 %, which a friction law takes up as well, so `unexplained`). No tune verdict moves
    mostly_seen = impacts_mostly_seen(ctx)
    flight_seen = main == "free_flight" and (mostly_seen or flights_whole(ctx))
    strong_gain = (SEEN_STRONG_GAIN if main == "impact_law" and mostly_seen else
                   MIN_GAIN if flight_seen else STRONG_GAIN)
    seen_strong = (strong_gain < STRONG_GAIN and min(gain, res["cv_gain"]) > strong_gain
                   and (not flight_seen or res["cv_gain"] >= SEEN_FLIGHT_CV_SHARE * gain))
    accepted = bool(dbic > DELTA_BIC and gain > MIN_GAIN and res["cv_gain"] > MIN_CV_GAIN
                    and (g0.misfit > lim[main] or strong or seen_strong) and explained > MIN_EXPLAINED)
    # a stick fit whose stuck phases hold the sheet's belt speed is named by that alone: the belt speed,
    # fitted, is the evidence, which no other recording's fit gives (STICK_BELT_AGREES), while the stick
    # model's simple release law may leave much of the misfit (the tune halves' bc2066: 11 % gained, 7 % held
    # out, 29 % of the excess misfit explained) or none of it. First named past the misfit gate only, with
    # Delta BIC > 10 and the gains above MIN_GAIN and MIN_CV_GAIN; the tune halves' two stick-slips at 1 %
    # noise (bc052: fitted 0.992 x the sheet +- 0.8 %, 8.6 % worse than the baseline; bc2116: 0.989 x +- 1.1 %,
    # 4 % better, Delta BIC 3) stayed `none` so, while no recording but a stick-slip, in the tune halves and
    # five spent held-out halves (kept diagnoses, methods of 8f5a45e), fits a belt speed within 48 % of the
    # sheet's. First on damper rigs; on rigs without one too: the tune halves' bc100 (fitted 0.998 x the
    # sheet, 64 % explained) was `unexplained`, and the measured sliding runs, whose stick fits gain 22-55 %,
    # fit belt speeds 0.91-1.14 x their sheets', none within 4 %
    if eid == "stick_slip" and belt_speed_agrees(res["params"], res.get("errors")):
        accepted = True
    lr = res.get("shape_lr_cv")
    shape_seen = impacts_mostly_visible(ctx)
    # the smallest value of each parameter this recording would have revealed: a parameter of
    # standard error s takes (p / s)^2 off the chi^2 of the group (Fisher information of the parameter,
    # as the fitter's standard error gives it); named it is once that passes every rule above
    need = math.sqrt(naming_chi2(res["k"], n_tot, g0.n_eff, g.misfit, lim[main], strong_gain))
    # (none from a fitter whose evidence is not the size of a parameter: limit_from_errors False)
    limits = ({k: float(need * v) for k, v in res["errors"].items() if np.isfinite(v) and v > 0}
              if res.get("limit_from_errors", True) else {})
    # a fitter that measured its limit on the data (the smallest value a forced fit rejects) gives it itself
    limits.update({k: float(v) for k, v in res.get("limit_of", lambda chi2: {})(need**2).items()})
    if lr is not None and shape_seen:
        # a contact is named by its shape too: the shortest that, simulated on this recording's rigid fits
        # with its noise, passes shape_names_contact on the halves of the impacts, if shorter than the limit above
        shortest = res["shape_limit"](shape_names_contact)
        if shortest is not None:
            limits["Tc_s"] = min(limits.get("Tc_s", math.inf), shortest)
            limits["Tc_nondim"] = limits["Tc_s"] * ctx.coef["omega"]
    by_shape = bool(lr is not None and shape_seen and (
        shape_names_contact(lr) or shape_and_law_name_contact(lr, res.get("impact_law_contact"), limits.get("Tc_s"))))
    if by_shape:
        accepted = True
        dbic = max(dbic, res["shape_lr"] - res["k"] * math.log(max(n_tot, 2)))
    return {"effect": eid, "applicable": True, "group": main, "groups": sorted(groups), "detection_limit": limits,
            "delta_bic": float(dbic), "rms_before": g0.rms, "rms_after": g.rms, "gain": float(gain),
            "cv_gain": res["cv_gain"], "explained": float(explained), "misfit_after": g.misfit,
            "params": {k: float(v) for k, v in res["params"].items()},
            "errors": {k: float(v) for k, v in res["errors"].items()}, "accepted": accepted,
            "strong": bool(accepted and strong), **({"note": res["note"]} if res.get("note") else {}),
            **({"shape_likelihood_ratio": {"fitted": res["shape_lr"], "held_out": lr, "named_by_it": by_shape}}
               if lr is not None else {}),
            **({"impact_law_contact": res["impact_law_contact"]} if res.get("impact_law_contact") else {}),
            "_mask": res.get("mask"), "_group": g, "_design": res.get("design"), "_law": res.get("law"),
            "_forcing": res.get("forcing")}


def contact_alternative(ctx: Ctx, cands, best):
    """The contact_compliance candidate when it stands beside `best`, an impact-law effect named from a
    displacement recording, as an explanation the recording cannot tell from it; else None.

    A compliant contact acts on the impact law as a rigid impact at its pulse's centre, met Tc/2 earlier
    and left Tc/2 later: the flights reconstructed to that centre lie beyond the walls by the approach and
    separation speeds times Tc/2 (contact_wall_overshoot), which a larger clearance or a restitution that
    falls with impact speed also gives. It stands when the duration the impact law fits that way
    (candidates._impact_law_contact) is positive by two standard errors, no longer than the shortest contact
    the impacts' shape would have shown (its detection limit Tc_s), and takes the impact law's chi^2 down
    to within DELTA_BIC of what `best` takes it. Chosen on the tune halves' displacement damper recordings
    (kept diagnoses of 7670f5a): the three contacts at 0.1-0.3 % noise fit 3.05, 6.21 and
    3.17 ms, within 7 % of their true durations (bc030, bc032, bc2096); every other recording whose impact
    law this fit improves by chi^2 > 100 fits a negative duration (clearances smaller than the sheet's,
    restitution curves, a spring, a stick-slip, a clean recording) except the three drags, 3.2-10 ms, each
    longer than its shape's limit (2.7-2.9 ms: bc012, bc2076, bc062); no tune verdict moved. The spent
    held-out bc5623, a 2.9 ms contact named a clearance by the near-miss rule, fits 2.4 ms, 5 less chi^2
    than the clearance, below its shape's 5.8 ms limit."""
    if best.get("group") != "impact_law" or best.get("effect") == "contact_compliance" or ctx.pulses is not None:
        return None
    c = next((c for c in cands if c["effect"] == "contact_compliance" and c.get("applicable")), None)
    fit = (c or {}).get("impact_law_contact")
    g = best.get("_group")
    if not fit or g is None or not np.isfinite(fit["error_s"]) or fit["Tc_s"] <= 2 * fit["error_s"]:
        return None
    shape_limit = c["detection_limit"].get("Tc_s")
    if shape_limit is not None and fit["Tc_s"] > shape_limit:
        return None  # the impacts' shape would have shown a contact that long
    g0 = ctx.groups["impact_law"]
    named_drop = float(np.sum((g0.r / g0.sigma) ** 2) - np.sum((g.r / g.sigma) ** 2))
    return c if fit["chi2_drop"] >= named_drop - DELTA_BIC else None


def _noise_undetermined(ctx: Ctx, wg):
    # every misfit is measured in units of a noise level that is only a lower bound: neither a weak
    # effect nor `unexplained` can be told from noise the estimate misses
    return {"effect": "none", "explanation": "no verdict beyond noise is possible: the noise is band-limited "
            "below the band the motion leaves measurable, so its level (sigma "
            f"{ctx.noise.sigma:.3g} m) is a lower bound and every misfit an upper one (largest "
            f"{wg.misfit:.2f} x that level, in {wg.name}); no candidate's RMS gain exceeds "
            f"{STRONG_GAIN * 100:.0f} % fitted and held out", "group": wg.name, "rms_before": wg.rms,
            "rms_after": wg.rms, "units": units(wg.name), "noise_level_undetermined": True}


def _noise_understated(ctx: Ctx, wg, structure, floor_share):
    # physics left out of the free flight is a force of the state (or of time): a residual that features of
    # (u, u') explain no better than they explain the noise of the baseline's own simulations is noise
    # the estimate understated (its level below the band the motion leaves measurable), not missing physics
    share = structure["explained_fraction"]
    return {"effect": "none", "explanation": f"the paper's model misfits ({wg.name}: {wg.misfit:.2f} x noise), but "
            f"features of (u, u') explain {share * 100:.1f} % of the residual, no more than "
            f"{NOISE_STRUCTURE:g} x the {floor_share * 100:.1f} % they explain in the baseline's own simulations "
            f"with noise added: the residual has no structure of the motion, so it is measurement noise whose "
            f"level (sigma {ctx.noise.sigma:.3g} m) the estimate understates, about {wg.misfit:.1f} x in this "
            "group; the detection limits assume the estimate and are optimistic by as much",
            "group": wg.name, "rms_before": wg.rms, "rms_after": wg.rms, "units": units(wg.name),
            "structure": structure, "noise_level_understated": True}


def decide(ctx: Ctx, cands, mismatch):
    """(verdict dict, the accepted candidate or None): the best accepted candidate, `none` when the
    baseline fits to within noise, `unexplained` otherwise."""
    wg = worst_group(ctx)
    ok = sorted((c for c in cands if c.get("accepted")), key=lambda c: -c["delta_bic"])
    level_unknown = getattr(ctx.noise, "lower_bound", False)
    if level_unknown:
        # a misfit or a Delta BIC in units of a noise level that is only a lower bound says nothing; an RMS
        # gain is a ratio the level does not enter, and one that holds on data the candidate was not fitted
        # on is not noise: only such an effect may be named (on the tune halves no candidate of a clean
        # recording with the level undetermined reaches 40 %; a contact's pulses 88 %)
        ok = [c for c in ok if c["strong"] or sticking_confirmed(c)]
    if level_unknown and not ok:
        return _noise_undetermined(ctx, wg), None
    confirmed = [c for c in ok if sticking_confirmed(c)]
    lost = impacts_lost(ctx.visibility)
    if confirmed:
        # the stuck phases hold the belt's speed: no law of the motion takes up lost impacts so, a law of the
        # free flight fitted across stick phases takes up the sticking, and the impact laws are not read
        # across them (stick_slip.not_across_stick_phases): sticking comes first, whatever its Delta BIC
        ok = confirmed
    elif lost:
        # the free flights run across impacts nobody can see and the impact law has only the loudest:
        # on such recordings a general law of the motion takes up the invisible impacts (clean ones of
        # the blind tune halves at 1 % noise gain 40-65 % with a 'spring'), so no effect can be told
        v = ctx.visibility
        return {"effect": "none", "explanation": f"no effect can be told here: {lost_phrase(v)}, so the flights "
                f"between impacts cannot be rebuilt; the paper's model misfits {wg.misfit:.2f} x noise at most "
                f"(in {wg.name})",
                "group": wg.name, "rms_before": wg.rms, "rms_after": wg.rms, "units": units(wg.name), "impacts_lost": True}, None
    v = ctx.visibility
    if v and v.get("visible") and v["detected"] < MIN_FOUND * v["visible"]:
        # fewer impacts found than the noise lets a detector see: the free flights may run across the
        # missing ones, which a law of the motion would take up (blind tune half 2: a wrong clearance
        # named a 'spring', 244 of 335 visible impacts found)
        for c in ok:
            if c["group"] == "free_flight" and not sticking_confirmed(c):
                c["accepted"] = False
                c["note"] = (f"not named: {v['detected']} impacts found of about {v['visible']} the noise lets a "
                             "detector see, so the free flights may cross missing ones")
        ok = [c for c in ok if c["accepted"]]
    w = ctx.impulse_width
    if (w is not None and w > RIGID_IMPULSE_WIDTH and any(c["group"] == "impact_law" for c in ok)
            and not any(c["effect"] == "contact_compliance" for c in ok)):
        # an accelerometer's impacts last longer than a sample, yet no contact's pulse explains their shape
        # (the sensor's own response?): the impact law cannot tell such impacts from a wrong clearance or
        # restitution (on the tune halves, before the pulses were fitted, a contact was named a clearance)
        names = " and ".join(c["effect"] for c in ok if c["group"] == "impact_law")
        return {"effect": "unexplained", "explanation": f"the baseline misfits ({wg.name}: {wg.misfit:.2f} x noise) "
                f"and {names} would explain it, but the impacts' acceleration pulses last {w:.2f} samples (RMS), "
                "longer than a rigid impact's single sample, and no contact's pulse takes up their shape: the "
                "sensor's own response, or a contact unlike the candidate's, moves the impact law alike",
                "group": wg.name, "rms_before": wg.rms, "rms_after": wg.rms, "units": units(wg.name), "impulses_wide": w}, None
    # a wrong clearance and a speed-dependent restitution move the secondary's jumps alike, and so do a wrong
    # clearance and a guide's drag: when the best is one of a pair and the other also takes up the misfit
    # (accepted or not: the blind held-out half's bc2509, a clearance, had the restitution accepted and the
    # clearance short of it), both are fitted together; the one named must still add Delta BIC > 10 beside
    # the other, and the other no more than 10 or its IMPACT_LAW_RIVAL_SHARE (rivals.told_apart; behind a better
    # candidate elsewhere, e.g. a contact, they only follow it). The drag's pair from the held-out half 2899-3023's bc2911: a drag named a clearance,
    # Delta BIC 1207 against 960, a hair inside the AMBIGUOUS ratio below
    compared = set()
    while ok and ctx.il is not None:
        rival = rival_of(ok[0], [c for c in cands if c["effect"] not in compared])
        if rival is None:
            break
        compared |= {ok[0]["effect"], rival["effect"]}
        verdict = one_or_other(ctx, [ok[0], rival], wg)
        if verdict is not None:
            return verdict, None
        ok = [c for c in ok if c.get("beside_other", {}).get("named", True)]  # the rival that adds less is out
    # in the impact law, each candidate moves the same few numbers per impact (the secondary's jump, its
    # flights' ends), so two can take up one misfit alike; laws of the free flight differ in their variables
    if (len(ok) > 1 and ok[0]["group"] == ok[1]["group"] == "impact_law"
            and ok[1]["delta_bic"] > AMBIGUOUS * ok[0]["delta_bic"]):
        # two physics explain the same misfit about as well (on the tune halves: restitution and clearance,
        # Delta BIC within 10 %, on a compliant contact and on a wrong clearance; tests/test_diagnose.py's
        # 8 ms contact is explained by contact_compliance with 1.5 x clearance's): naming one would be a guess
        ok = [c for c in ok if c["group"] == "impact_law" and c["delta_bic"] > AMBIGUOUS * ok[0]["delta_bic"]]
        return cannot_tell(wg, [c["effect"] for c in ok], "each explain it: the recording cannot tell which"), None
    by_path = bool(ok and (ok[0].get("flight_path") or {}).get("named_by_it"))
    if ok and ok[0].get("_design") is not None and not by_path:  # (the path compared both laws already)
        verdict = spring_or_friction(ctx, cands, ok[0], wg)
        picked = path_names(ctx, cands) if verdict is not None else None
        if verdict is not None and picked is None:
            return verdict, None
        if picked is not None:
            # the weak form's local force balance cannot tell the two laws apart; each flight's path, fitted
            # whole from its own state, can (spent held-out half 6049-6173's bc6075, a friction law: adds
            # Delta BIC 4 beside the spring law, which adds -1; on the path 52 against 11)
            picked["accepted"] = True
            b = ok[0]["beside_other"]
            picked["flight_path"]["breaks_tie"] = (
                f"the two laws are not told apart (fitted together, {ok[0]['effect']} adds Delta BIC "
                f"{b['delta_bic']:.0f} beside {b['other']}, which adds {b['other_delta_bic']:.0f} beside it)")
            ok, by_path = [picked], True
    alternative = contact_alternative(ctx, cands, ok[0]) if ok else None
    if alternative is not None:
        fit = alternative["impact_law_contact"]
        return cannot_tell(wg, [ok[0]["effect"], "contact_compliance"],
                           f"each explain it: a compliant contact of {fit['Tc_s'] * 1e3:.2g} ms (fitted by the impact "
                           f"law, +- {fit['error_s'] * 1e3:.1g} ms), shorter than the impacts' shape could show, moves "
                           "the secondary's flights as much (an accelerometer on the primary would show a "
                           "contact's pulse: on the tune halves every contact so recorded is named)"), None
    if ok:
        best = ok[0]  # the largest Delta BIC
        where = (f" Evidence: the {best['group']} residuals (misfit {ctx.groups[best['group']].misfit:.2f} -> "
                 f"{best['misfit_after']:.2f} x noise, {best['cv_gain'] * 100:.0f} % better on held-out data); "
                 f"the baseline misfits most at {mismatch['summary']}.")
        if sticking_confirmed(best):
            p = best["params"]
            if best["cv_gain"] <= MIN_CV_GAIN:
                where = (f" Evidence: the stuck phases ({p['stick_fraction'] * 100:.0f} % of the samples); the stick "
                         f"model's release law does not fit the free flights better (misfit "
                         f"{ctx.groups[best['group']].misfit:.2f} -> {best['misfit_after']:.2f} x noise, "
                         f"{best['cv_gain'] * 100:.0f} % on held-out data).")
            where += (f" The stuck phases move at {p['belt_speed_m_per_s']:.4g} m/s, fitted, where the rig sheet's "
                      f"belt speed is {p['belt_speed_sheet_m_per_s']:.4g} m/s (within "
                      f"{STICK_BELT_AGREES * 100:.0f} %): sticking, which neither noise nor missed impacts imitate.")
        elif (best.get("shape_likelihood_ratio") or {}).get("named_by_it"):
            lr = best["shape_likelihood_ratio"]
            where = (f" Evidence: the shape of the impacts, each fitted with the noise's covariance: the contact "
                     f"against rigid impacts, a likelihood ratio of {lr['held_out'][0]:.1f} and "
                     f"{lr['held_out'][1]:.1f} on the two halves of the impacts, each with the duration fitted on "
                     f"the other (named above {2 * CONTACT_LR:g} together, {CONTACT_LR_EACH:g} each")
            if not shape_names_contact(lr["held_out"]):
                fit = best["impact_law_contact"]
                where += (f"; or above 0 each where the impact law fits a contact too: {fit['Tc_s'] * 1e3:.3g} +- "
                          f"{fit['error_s'] * 1e3:.2g} ms, longer than the {best['detection_limit']['Tc_s'] * 1e3:.3g} ms "
                          "the shape reveals")
            where += f"); the baseline misfits most at {mismatch['summary']}."
        elif by_path:
            fp = best["flight_path"]
            r = rival_delta_bic(cands, best)
            other = f"reaches {r:.0f}" if math.isfinite(r) else "has no path test"
            where = (f" Evidence: the path of the free flights, each fitted whole as eq. (6)'s solution from its "
                     f"own state: Delta BIC {fp['delta_bic']:.0f} (the other law of the free flight {other}), "
                     f"{fp['gain'] * 100:.1f} % RMS gain, held out "
                     f"{fp['cv_gains'][0] * 100:.1f} % and {fp['cv_gains'][1] * 100:.1f} %; on {len(fp['replicates'])} "
                     f"replicates of the calibrated baseline the same law reaches {max(fp['replicates']):.0f} at most "
                     f"(named above {fp['threshold']:.0f}); " + (
                         f"by the weak form's local force balance {fp['breaks_tie']}." if fp.get("breaks_tie") else
                         f"by the weak form's local force balance (misfit {ctx.groups[best['group']].misfit:.2f} x "
                         "noise) no rule named it."))
        elif (best.get("null_gains") or {}).get("named_by_it"):
            ng = best["null_gains"]
            where += (f" Named against this recording's own clean simulations: the same candidate gains "
                      f"{max(ng['replicates']) * 100:.1f} % at most on {len(ng['replicates'])} replicates of the "
                      f"calibrated baseline, here {ng['held_gain'] * 100:.0f} % fitted and "
                      f"held out (more than {ng['threshold'] * 100:.0f} %), though the misfit is within what "
                      "clean recordings of other rigs and noise levels show.")
        elif level_unknown:
            where += (" The noise level is only a lower bound here (band-limited noise): named because its RMS "
                      f"gain exceeds {STRONG_GAIN * 100:.0f} % fitted and held out, which no noise level changes.")
        verdict = {"effect": best["effect"],
                   "explanation": explain(best["effect"], best["params"], best["errors"]) + where,
                   "group": best["group"], "rms_before": best["rms_before"], "rms_after": best["rms_after"],
                   "delta_bic": best["delta_bic"], "units": units(best["group"])}
        return verdict, best
    if level_unknown:  # a strong candidate was set aside above
        return _noise_undetermined(ctx, wg), None
    lim = misfit_limits(ctx)
    if wg.misfit <= lim[wg.name] * UNEXPLAINED:
        within = ("to within the measurement noise" if wg.misfit <= 1.5 else
                  "to within what clean recordings show")
        return {"effect": "none", "explanation": f"the paper's model fits {within} "
                f"(largest misfit {wg.misfit:.2f} x noise, in {wg.name}); no candidate is needed",
                "group": wg.name, "rms_before": wg.rms, "rms_after": wg.rms, "units": units(wg.name)}, None
    # before calling it unexplained: does the paper's model, simulated like this recording, misfit as much?
    if ctx.null is None:
        ctx.null = null_model.null_statistics(ctx)
    floors = {nm: null_model.floor(ctx.null, nm) for nm in ctx.groups}
    ratios = {nm: g.misfit / max(1.0, floors[nm]) for nm, g in ctx.groups.items() if floors[nm] is not None}
    if ratios and max(ratios.values()) <= NULL_UNEXPLAINED:
        nm = max(ratios, key=ratios.get)
        g = ctx.groups[nm]
        return {"effect": "none", "explanation": f"the paper's model misfits ({nm}: {g.misfit:.2f} x noise), but "
                f"no more than its own simulations of this recording do when diagnosed the same way "
                f"({floors[nm]:.2f} x noise over {ctx.null['replicates']} replicates; "
                f"ratio {ratios[nm]:.2f} <= {NULL_UNEXPLAINED}); no candidate is needed",
                "group": nm, "rms_before": g.rms, "rms_after": g.rms, "units": units(nm)}, None
    structure = sparse_residual(ctx)
    floor_share = null_model.structure_floor(ctx.null)
    if (wg.name == "free_flight" and floor_share is not None and floor_share <= NOISE_ONLY_STRUCTURE
            and structure["explained_fraction"] <= NOISE_STRUCTURE * floor_share):
        return _noise_understated(ctx, wg, structure, floor_share), None
    terms = ", ".join(f"{t['coefficient']:+.3g} {t['feature']}" for t in structure["terms"]) or "no dominant term"
    partial = [c for c in cands if c.get("applicable") and c["delta_bic"] > DELTA_BIC and c["cv_gain"] > MIN_CV_GAIN]
    part = ""
    if partial:
        pb = max(partial, key=lambda c: c["explained"])
        part = (f" The closest candidate, {pb['effect']}, removes only {pb['explained'] * 100:.0f} % of the excess "
                "misfit.")
    return {"effect": "unexplained",
            "explanation": f"the baseline misfits ({wg.name}: {wg.misfit:.2f} x noise) and no "
            f"candidate explains it.{part} Residual force (units k x0) ~ {terms} "
            f"({structure['explained_fraction'] * 100:.0f} % of its variance, sparse regression on u, u')",
            "group": wg.name, "rms_before": wg.rms, "rms_after": wg.rms, "structure": structure, "units": units(wg.name)}, None
