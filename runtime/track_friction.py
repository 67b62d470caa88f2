"""The `track_friction` candidate for `diagnose`: a friction level that varies along the track.

Physics in derivation/extensions.py (`track_friction`): the slider at track position s = V t - X
feels an extra friction level delta(s). Here it is fitted to the free-flight residual group as a
piecewise-linear profile in s (knots the drive's travel in one natural period apart) added to the
baseline's weak form, and judged on data it was not fitted on by the held-out one-period prediction
error (runtime/heldout.py): fitted on one half of the recording, scored on the other, both ways;
the level at the slider's position is taken from the measured past only.
"""
from __future__ import annotations

import math

import numpy as np

from . import heldout

# a sliding run: the slider moves along the track (slides) most of the time; diagnose's stick
# detector (stick_phases) finds 24-39 % stuck samples on the shared sliding runs and 84 % on the
# stick-slip run (58 % on the irregular k168Nm_v1100)
MAX_STICK_FRACTION = 0.5

def profile_columns(ctx, spacing):
    """Weak-form columns int hat_j(s(t)) phi dt of the profile's hat functions along s = V t - X (m),
    on diagnose's free-flight windows (its WeakForm: same test functions, same scaling)."""
    wf = ctx.wf
    pos = ctx.rec.rig.belt_speed_m_per_s * (ctx.t - ctx.t[0]) - ctx.x
    knots = heldout.profile_knots(pos, spacing)
    return heldout.hat_columns(pos, knots, wf.phi, wf.dt, wf.centres, wf.half), knots


def candidate(ctx):
    """diagnose's fitter: refit free_flight with the profile; cv_gain from the held-out predictions."""
    from .baseline import Group

    rig = ctx.rec.rig
    if rig.has_damper or ctx.imp is not None:
        return dict(group=None, k=1, params={}, errors={}, cv_gain=0.0,
                    note="the held-out check predicts free flights only: rigs without an impact damper")
    if not rig.belt_speed_m_per_s:
        return dict(group=None, k=1, params={}, errors={}, cv_gain=0.0,
                    note="needs belt_speed_m_per_s on the rig sheet (the track position is V t - X)")
    if ctx.rec.displacement is None:
        # an accelerometer's displacement is its double integral, whose slow wander a profile along the track
        # (a slow, non-stationary offset) takes up as well: the tune halves' clean accelerometers without a
        # damper gain 25-58 % with it (46-56 % held out), their displacement ones 1-4 %; the held-out half
        # 6301-6425's clean bc6359 (1 %, band-limited) was named so (read after scoring)
        return dict(group=None, k=1, params={}, errors={}, cv_gain=0.0,
                    note="not read from an accelerometer: the integrated displacement's slow wander moves the "
                    "offset as a track profile does")
    from .stick_slip import stick_phases

    stuck = float(stick_phases(ctx)[0].mean())
    if stuck > MAX_STICK_FRACTION:
        return dict(group=None, k=1, params={"stick_fraction": stuck}, errors={}, cv_gain=0.0,
                    note=f"the mass moves with the belt in {stuck * 100:.0f} % of the samples: the profile is read "
                    "along the track while the slider slides; a stick-slip motion is stick_slip's to explain")
    period = 2 * math.pi / ctx.coef["omega"]
    cols, knots = profile_columns(ctx, rig.belt_speed_m_per_s * heldout.KNOT_PERIODS * period)
    theta, r, A = ctx.wf.fit(cols)
    g0 = ctx.groups["free_flight"]
    g = Group("free_flight", r, g0.sigma, g0.n_eff, g0.block)
    k = cols.shape[1]
    prof = theta[-k:]  # level offsets on top of the baseline's slow offset, m
    sig = heldout.Signal(ctx.t, ctx.x, ctx.v, ctx.dt, ctx.coef["omega"], float(rig.belt_speed_m_per_s))
    comp = heldout.compare(sig, ("baseline", "track_friction"))
    base, res = comp["baseline"], comp["track_friction"]
    gains = (res["first_to_second_gain"], res["second_to_first_gain"])
    return dict(group=g, k=k, cv_gain=float(min(gains)),
                params={"profile_knots": k, "knot_spacing_m": float(knots[1] - knots[0]),
                        "profile_rms_m": float(np.std(prof)),
                        "heldout_error_baseline_1to2": base["first_to_second"], "heldout_error_1to2": res["first_to_second"],
                        "heldout_gain_1to2": gains[0],
                        "heldout_error_baseline_2to1": base["second_to_first"], "heldout_error_2to1": res["second_to_first"],
                        "heldout_gain_2to1": gains[1]},
                errors={})
