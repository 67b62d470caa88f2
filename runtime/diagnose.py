"""`impactdamper diagnose`: find the physics the paper's model leaves out, from a recording.

Pipeline (all fits are piece by piece, so the sensitivity of impacting motion never matters):

1. Clean: uniform resampling, impulsive spikes removed (runtime/signal.remove_spikes), a slowly
   wandering offset fitted with the model (piecewise-linear in time).
2. Impacts (rigs with a damper): kinks in X found by one-sided velocity fits; each impact is fitted
   locally (a cubic background plus a velocity jump), which gives its time, the primary's velocity
   before and its jump. The secondary's velocity on each flight is reconstructed from the wall
   positions at consecutive impacts (it flies freely between them in the paper's model).
3. Baseline: the paper's model calibrated to the recording, in three residual groups, all in metres:
     free_flight   eq. (6) integrated against test functions between impacts (force / k);
     impact_shape  the local impact fits (displacement recordings);
     impulse_shape the acceleration pulse of each isolated impact (accelerometers, m/s^2;
                   runtime/impulse_shape.py);
     impact_law    momentum and restitution at each impact (velocity error / omega).
   Each group has a noise model propagated from the measured noise level, so a clean recording
   scores chi^2 / n near 1.
4. Mismatch: where the baseline residual exceeds its noise: in time, cycle phase, velocity
   (high speed, near belt speed), displacement, near impacts, and in the residual's spectrum.
5. Candidates (derivation/extensions.py, generated/extensions.py): each refits its group with its
   extra parameters; chosen by BIC with the known noise (Delta BIC > 10), a relative RMS gain, and
   a two-fold blocked cross-validation (fitted on one half of the recording, scored on the other).
   A law of the free flight is also judged by the path it gives (runtime/flight_path.py: whole flights
   fitted as eq. (6)'s solution), which names it where nothing else is named and its replicates do not
   reach it.
6. Verdict: the best accepted candidate, `none` when the baseline fits to within noise, or
   `unexplained` (with a sparse regression of the residual on state features) otherwise.
7. Closing the loop (runtime/simulation_check.py, runtime/effect_simulation.py): the baseline and the
   named effect's model simulated and compared with the recording; a named effect whose simulation
   loses the recording's motion is set aside and the verdict decided again.

Modules: runtime/signal.py and runtime/noise.py (step 1, shared with identify), runtime/impacts.py (2),
runtime/impulse_shape.py and runtime/baseline.py (3), runtime/verdict.py (4, 6) with runtime/rivals.py (rival effects fitted together), runtime/candidates.py (5); this one orchestrates.
"""
from __future__ import annotations

from ..generated.extensions import EFFECT_IDS
from .baseline import build_context
from .candidates import FITTERS
from .recording import Recording
from .flight_path import name_by_path, path_evidence
from .misfit_location import localize
from .null_gains import name_against_null
from .verdict import decide, impacts_lost, lost_phrase, mostly_seen_by, score_candidate


def diagnose(rec: Recording, log=lambda m: None, plots_dir=None, plots_format="png") -> dict:
    from . import null_model

    ctx = build_context(rec, log)
    ctx.visibility = null_model.impact_visibility(ctx)
    base = {k: dict(rms=g.rms, misfit=g.misfit, n=len(g.r)) for k, g in ctx.groups.items()}
    log("baseline: " + ", ".join(f"{k} misfit {v['misfit']:.2f}" for k, v in base.items()))
    mismatch = localize(ctx)
    cands = []
    for eid in EFFECT_IDS:
        c = score_candidate(ctx, eid, FITTERS[eid](ctx))
        cands.append(c)
        if c["applicable"]:
            log(f"  {eid}: delta BIC {c['delta_bic']:9.1f}, RMS gain {c['gain'] * 100:5.1f} %, CV gain "
                f"{c['cv_gain'] * 100:5.1f} %" + ("  accepted" if c["accepted"] else ""))
    # the laws of the free flight judged by the path they give, whole flights
    path_evidence(ctx, cands, log)
    # a near miss measured against what it gains on this recording's own clean replicates
    name_against_null(ctx, cands, log)
    # where nothing is named yet, a law of the free flight by the path it gives (runtime/flight_path.py)
    name_by_path(ctx, cands, log)
    verdict, best = decide(ctx, cands, mismatch)
    from . import simulation_check  # closing the loop: runtime/simulation_check.py

    augment = any(c["effect"] == "track_friction" and c["applicable"] for c in cands)

    def check(verdict, best):
        named = None if best is None else {"effect": best["effect"], "params": best["params"], "_law": best.get("_law")}
        return simulation_check.for_diagnosis(ctx, verdict, plots_dir, augment=augment, fmt=plots_format, named=named)

    sim = check(verdict, best)
    while best is not None and simulation_check.contradicts(sim):
        # the named effect, simulated as fitted, loses the recording's motion: not named; decided again
        best["accepted"] = False
        best["note"] = "not named: " + simulation_check.contradiction(sim)
        log(f"  {best['effect']}: {best['note']}")
        verdict, best = decide(ctx, cands, mismatch)
        sim = check(verdict, best)
    if plots_dir:
        from . import plots

        plots.diagnosis(plots_dir, ctx, best, fmt=plots_format)
        verdict["plots"] = str(plots_dir)
    for c in cands:
        c.pop("_mask", None)
        c.pop("_group", None)
        c.pop("_design", None)
        c.pop("_law", None)
        c.pop("_forcing", None)
    baseline = {"params": {k: float(v) for k, v in ctx.coef.items()}, "groups": base, "noise_m": ctx.sigma_x,
                "spikes_removed": ctx.spikes, "impacts": 0 if ctx.imp is None else int(len(ctx.imp.t))}
    if rec.rig.friction:  # the fit held to the sheet's friction (baseline._hold_friction_to_sheet), and without
        baseline["friction"] = {"sheet": dict(rec.rig.friction), "tolerance": rec.rig.friction_tolerance,
                                "fitted_without_sheet": {k: float(v) for k, v in ctx.friction_free_fit.items()},
                                "prior_sd": ctx.friction_prior_sd}
    if ctx.noise is not None:  # the noise as a process: its kind, autocorrelation, whether sigma is a lower bound
        baseline["noise"] = ctx.noise.as_dict()
    if ctx.imp is not None:
        baseline["impacts_between_others"] = ctx.impacts_between_others
        if ctx.flight_omega is not None:  # fitted on the gaps the search ran on (rad/s), beside the sheet's
            baseline["flight_omega_rad_per_s"] = {"fitted": ctx.flight_omega, "sheet": ctx.omega_rig,
                                                  "fits_gaps_better_by": ctx.flight_omega_drop,
                                                  "used": "fitted" if ctx.flight_omega_taken else "from the rig sheet"}
        baseline["free_flight_across_impacts"] = ctx.free_flight_across_impacts
    if ctx.impulse_width is not None:
        baseline["impulse_width_samples"] = ctx.impulse_width
    if ctx.visibility is not None:
        baseline["impact_visibility"] = ctx.visibility
        # whether the rules for impacts mostly seen apply, and why (verdict.mostly_seen_by)
        baseline["impacts_mostly_seen"] = mostly_seen_by(ctx)
    if ctx.il is not None:
        p, q = ctx.il[3]
        baseline["params"].update(rm=float(q), chi=float(p[0] * (1 + q) - 1))
    baseline["origin"] = parameter_origins(rec, ctx)
    if rec.rig.has_damper and ctx.half_clearance:
        baseline["clearance_m"] = float(2 * ctx.half_clearance)  # the walls the baseline's impact law uses
    warnings = list(rec.warnings) + unphysical(baseline["params"])
    # per candidate: "nothing larger than this" when the verdict does not name it
    verdict["detection_limits"] = {c["effect"]: c["detection_limit"] for c in cands if c.get("detection_limit")}
    if ctx.null is not None:  # asked for by the verdict (runtime/null_model.py)
        baseline["null_model"] = {"replicates": ctx.null["replicates"], "impacts": ctx.null["impacts"],
                                  "friction_law": ctx.null["friction_law"], "notes": ctx.null["notes"],
                                  "floors": {k: null_model.floor(ctx.null, k) for k in ctx.groups},
                                  "structure_floor": null_model.structure_floor(ctx.null)}
    out = {"verdict": verdict, "baseline": baseline, "candidates": cands, "mismatch": mismatch,
           "detection_limits": verdict["detection_limits"],
           "recording": rec.path, "warnings": warnings}
    out["simulation_check"] = sim
    lost_in_noise(out)
    if rec.rig.source is not None:
        out["source"] = rec.rig.source
    return out


def parameter_origins(rec: Recording, ctx) -> dict:
    """Where each baseline parameter comes from: fitted to this recording, or from the rig sheet."""
    out = {"omega": "fitted", "x0": "from the rig sheet" if rec.rig.static_offset_m is not None else "fitted",
           "friction": "fitted with the rig sheet's as a prior" if rec.rig.friction else "fitted"}
    if rec.rig.has_damper:
        out["rm, chi"] = "fitted (impact law)" if ctx.il is not None else "from the rig sheet"
        out["clearance"] = "from the rig sheet"
    return out


def unphysical(params: dict) -> list:
    """Warnings for a calibrated baseline outside the paper's model's domain (its friction law has a
    limit cycle for alpha < 0 < gamma only; 0 < rm, 0 < chi <= 1): the verdict is then about a model
    `simulate` would refuse."""
    out = []
    a, g = params.get("alpha"), params.get("gamma")
    if a is not None and g is not None and not (a < 0 < g):
        out.append(f"the fitted friction law (alpha {a:.3g}, gamma {g:.3g}) is outside alpha < 0 < gamma, where "
                   "the paper's model has a limit cycle: its fit ran across something it does not model "
                   "(missed impacts, sticking); read the verdict with care")
    rm, chi = params.get("rm"), params.get("chi")
    if rm is not None and chi is not None and not (rm > 0 and 0 < chi <= 1):
        out.append(f"the impact law's fitted mass ratio {rm:.3g} and restitution {chi:.3g} are unphysical "
                   "(need rm > 0, 0 < chi <= 1): the simulation check uses the rig sheet's")
    return out


OWN_EVIDENCE = ("stick_slip", "track_friction")  # named by stuck phases and the track, not by impacts


def lost_in_noise(out):
    """With most of the model's impacts below this recording's noise (null_model.impact_visibility),
    the flights and the impact law are reconstructed across impacts nobody can see: a Fisher-information
    limit from those fits would claim a sensitivity the recording does not have. Each candidate's
    detection limit then says so instead of giving a number."""
    if out["verdict"].get("noise_level_undetermined"):
        why = "not determinable: the noise's level is only a lower bound (band-limited below the measurable band)"
        out["verdict"]["detection_limits"] = out["detection_limits"] = {
            c["effect"]: {"not determinable": why} for c in out["candidates"] if c.get("applicable")}
        return
    vis = out["baseline"].get("impact_visibility")
    if not impacts_lost(vis):
        return
    why = f"not determinable: {lost_phrase(vis)}, so flights and impacts cannot be reconstructed"
    # every effect of the damper's too, where too few impacts were found to fit it at all (not applicable):
    # its limit is what the lost impacts leave undetermined, not absent
    limits = {c["effect"]: {"not determinable": why} for c in out["candidates"]
              if c.get("applicable") or c["effect"] not in OWN_EVIDENCE}
    out["verdict"]["detection_limits"] = out["detection_limits"] = limits
