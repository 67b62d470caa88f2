"""Candidate effects (derivation/extensions.py): each refits the residual group it acts on.

Each fitter returns the refitted group(s), its parameter count k, fitted parameters with standard
errors, and a two-fold blocked cross-validated gain (fitted on one half, scored on the other).
"""
from __future__ import annotations

import math

import numpy as np

from ..generated import extensions as ext
from ..generated.extensions import EFFECT_IDS, EFFECTS
from .baseline import CLEARANCE_RANGE, Ctx, Group, impulse_group
from .impacts import contact_departure, fit_impacts, impact_law_residuals
from . import candidate_forms
from . import guide_drag
from . import impulse_shape
from . import stick_slip
from .stick_slip import not_across_stick_phases
from . import track_friction as _track_friction


def _ff_features(ctx: Ctx, name):
    """Dimensional feature columns (-x0 df/dp) of a free-flight effect, on the weak-form windows."""
    x0, w = ctx.coef["x0"], ctx.coef["omega"]
    u = (ctx.x - ctx.offset) / x0
    up = ctx.v / (x0 * w)
    rel = np.zeros_like(u) if ctx.v2_samples is None else np.nan_to_num((ctx.v2_samples - ctx.v) / (x0 * w))
    fn = getattr(ext, f"{name}_features")
    feats = np.array([fn(a, b, c) for a, b, c in zip(u, up, rel)]) if len(u) < 20000 else _vector_features(name, u, up, rel)
    return np.column_stack([ctx.wf.conv(-x0 * feats[:, j]) for j in range(feats.shape[1])])


def _vector_features(name, u, up, rel):
    import numba

    fn = getattr(ext, f"{name}_features")

    @numba.njit
    def loop(u, up, rel):
        n0 = len(fn(u[0], up[0], rel[0]))
        out = np.empty((len(u), n0))
        for i in range(len(u)):
            r = fn(u[i], up[i], rel[i])
            for j in range(n0):
                out[i, j] = r[j]
        return out

    return loop(u, up, rel)


def _cv_gain_regression(wf, extra):
    """Two-fold blocked CV: fit on one half of the windows, residual on the other, both ways."""
    gains = []
    for b in (0, 1):
        tr, te = wf.block != b, wf.block == b
        _, r_base, _ = wf.fit(rows=tr)
        _, r_c, _ = wf.fit(extra, rows=tr)
        rb, rc = np.sqrt(np.mean(r_base[te] ** 2)), np.sqrt(np.mean(r_c[te] ** 2))
        gains.append(1 - rc / rb)
    return float(np.mean(gains))


def candidate_free_flight(ctx: Ctx, name, param_names, needs_damper=False):
    if needs_damper and ctx.v2_samples is None:
        return None
    extra = _ff_features(ctx, name)
    theta, r, A = ctx.wf.fit(extra)
    g0 = ctx.groups["free_flight"]
    g = Group("free_flight", r, g0.sigma, g0.n_eff, g0.block)
    # parameter uncertainties from the least-squares covariance, residual variance as measured
    cov = np.linalg.pinv(A.T @ A) * np.mean((r * ctx.wf.norm) ** 2) * 4  # four-fold window overlap
    k = extra.shape[1]
    vals = theta[-k:]
    errs = np.sqrt(np.abs(np.diag(cov)[-k:]))
    return dict(group=g, k=k, params=dict(zip(param_names, vals)), errors=dict(zip(param_names, errs)),
                cv_gain=_cv_gain_regression(ctx.wf, extra))


NO_LAW = "too few impacts with a reconstructed flight on both sides to refit the impact law"


def _impact_law_scan(ctx: Ctx, lo, hi, flights_of, imp=None):
    """Minimise the impact-law chi^2 over one parameter q of the secondary's reconstruction.

    Returns (q, refitted group, q's standard error, cross-validated gain); the group None when too few
    impacts have a flight on both sides."""
    from scipy.optimize import minimize_scalar

    omega = ctx.coef["omega"]
    same = imp is None or imp is ctx.imp
    imp = ctx.imp if imp is None else imp
    # every q is scored on the same flights and impacts (the baseline's, or those of q's reference
    # value for re-fitted impacts): a q that marks flights invalid or trims impacts must not gain by
    # dropping residuals
    ref = 0.0 if lo <= 0.0 <= hi else 1.0
    # with the same standard errors: theirs grow with the reconstructed flights' speeds, and a q that
    # inflates them must not gain either (the residuals of every q are in the same order)
    if same and ctx.il is not None:
        ok0, only0, sig0 = ctx.flights()[2], ctx.il[5], ctx.il[1]
    else:
        fl0 = flights_of(ref)
        res0 = impact_law_residuals(imp, fl0, omega)
        if res0 is None:
            return ref, None, float("nan"), 0.0
        ok0, only0, sig0 = fl0[2], res0[5], res0[1]

    def chi2(q, blk=None):
        v_start, v_end, _ = flights_of(q)
        res = impact_law_residuals(imp, (v_start, v_end, ok0), omega, only=only0)
        if res is None or len(res[0]) != len(sig0):
            return 1e300, None
        res = (res[0], sig0) + tuple(res[2:])
        sel = slice(None) if blk is None else res[2] == blk
        return float(np.sum((res[0][sel] / res[1][sel]) ** 2)), res

    grid = np.linspace(lo, hi, 21)
    vals = [chi2(q)[0] for q in grid]
    j = int(np.argmin(vals))
    opt = minimize_scalar(lambda q: chi2(q)[0], bounds=(grid[max(0, j - 1)], grid[min(20, j + 1)]), method="bounded")
    q = float(opt.x)
    c0, res = chi2(q)
    if res is None:
        return ref, None, float("nan"), 0.0
    h = (hi - lo) * 1e-3
    curv = (chi2(q + h)[0] - 2 * c0 + chi2(q - h)[0]) / h**2
    err = math.sqrt(2 / curv) if curv > 0 else float("nan")
    gains = []
    for b in (0, 1):
        vb = [chi2(qq, 1 - b)[0] for qq in grid]
        qb = float(grid[int(np.argmin(vb))])
        base = chi2(0.0 if lo <= 0.0 <= hi else 1.0, b)[0]
        gains.append(1 - math.sqrt(chi2(qb, b)[0] / max(base, 1e-300)))
    return q, Group("impact_law", res[0], res[1], len(res[0]), res[2]), err, float(np.mean(gains))


def candidate_asymmetry(ctx: Ctx):
    """Wall distances from the secondary's flights. A common shift of both walls leaves every flight
    unchanged, so only their sum (the clearance) is identifiable; a sum that differs from the rig
    sheet's is the observable part of walls that are not where the sheet puts them."""
    if ctx.il is None:
        return None
    stuck = not_across_stick_phases(ctx)
    if stuck is not None:
        return stuck
    q, g, err, cv = _impact_law_scan(ctx, *CLEARANCE_RANGE, lambda scale: ctx.flights(clearance_scale=scale))
    if g is None:
        return dict(group=None, k=1, params={}, errors={}, cv_gain=0.0, note=NO_LAW)
    # the baseline is scale 1: the scan's CV baseline must be scale 1 too
    d = 2 * ctx.half_clearance
    return dict(group=g, k=1, params={"clearance_m": q * d, "clearance_over_sheet": q},
                errors={"clearance_m": err * d, "clearance_over_sheet": err}, cv_gain=cv,
                law=_impact_law_at(ctx, ctx.flights(clearance_scale=q)))


def _impact_law_at(ctx: Ctx, flights):
    """{rm, chi} the impact law refits with these flights (on the baseline's impacts and flights kept), for
    simulating the candidate (runtime/effect_simulation.py); None where it cannot."""
    v_start, v_end, _ = flights
    res = impact_law_residuals(ctx.imp, (v_start, v_end, ctx.flights()[2]), ctx.coef["omega"], only=ctx.il[5])
    if res is None:
        return None
    p, q = res[3]
    return {"rm": float(q), "chi": float(p[0] * (1 + q) - 1)}


def candidate_compliance(ctx: Ctx):
    if ctx.imp is None:
        return None
    if ctx.pulses is not None:  # an accelerometer's (baseline.build_context)
        return _compliance_pulses(ctx)
    peaks, walls, W = ctx.detected

    def shape(Tc, x=ctx.x):
        im = fit_impacts(ctx.t, x, peaks, walls, W, Tc=Tc, noise=ctx.noise, whiten=True)
        im.law_scale = ctx.imp.law_scale
        return im

    # per cross-validation block, the local fits' chi^2 with the noise's covariance (the likelihood)
    # and their residual sums, on a grid of contact durations, then a finer grid around the best: each
    # fit of all impacts is the costly part, so each Tc is fitted once
    def block_sums(Tc):
        im = shape(Tc)
        return _halves_chi2(im), np.array([np.sum(im.shape_r[im.shape_block == b] ** 2) for b in (0, 1)]), im

    grid = list(np.linspace(0, 2.5 * W * ctx.dt, 11))
    *table0, rigid = block_sums(0.0)  # the rigid fits, kept for the detection limit
    table = {0.0: tuple(table0), **{T: block_sums(T)[:2] for T in grid[1:]}}
    j = int(np.argmin([table[T][0].sum() for T in grid]))
    step = grid[1] - grid[0]
    for T in np.linspace(max(0.0, grid[j] - step), grid[j] + step, 7):
        if T not in table:
            table[T] = block_sums(T)[:2]
    Ts = sorted(table)
    Tc = min(Ts, key=lambda T: table[T][0].sum())
    gains, lr_cv = [], []
    for b in (0, 1):
        T_b = min(Ts, key=lambda T: table[T][0][1 - b])  # fitted on the other block
        gains.append(1 - math.sqrt(table[T_b][1][b] / max(table[0.0][1][b], 1e-300)))
        lr_cv.append(float(table[0.0][0][b] - table[T_b][0][b]))
    _, _, im = block_sums(Tc)
    g0 = ctx.groups["impact_shape"]
    groups = {"impact_shape": Group("impact_shape", im.shape_r, np.full(len(im.shape_r), ctx.sigma_x), g0.n_eff,
                                    im.shape_block)}
    params = {"Tc_s": Tc, "Tc_nondim": Tc * ctx.coef["omega"]}
    errors = {"Tc_s": ctx.dt / 2, "Tc_nondim": ctx.dt / 2 * ctx.coef["omega"]}
    if ctx.il is not None:
        # a compliant wall is met when the contact starts, not at the kink's centre: the walls the
        # secondary's flights reach are where the contact begins; refit them with the contact model
        q, g_il, _, _ = _impact_law_scan(ctx, *CLEARANCE_RANGE, lambda scale: ctx.flights(im, clearance_scale=scale), imp=im)
        if g_il is not None:
            groups["impact_law"] = g_il
            params["contact_clearance_over_sheet"] = q
    # what the contact does to the impact law with the baseline's (rigid) impacts: its flights lie beyond
    # the walls at each pulse's centre, by the approach speed times Tc/2 (contact_wall_overshoot); the
    # duration that fits best, signed (a negative one is no contact), for telling a contact the shape
    # cannot see from a clearance or restitution that moves the same impacts (verdict.contact_alternative)
    il_contact = _impact_law_contact(ctx, grid[-1])
    if il_contact is not None:
        params["Tc_impact_law_s"], errors["Tc_impact_law_s"] = il_contact["Tc_s"], il_contact["error_s"]
    # a compliant contact shows in the shape of each impact; the walls it moves in the impact law are what
    # a different clearance also moves (on the blind tune halves it took up a speed-dependent restitution)
    # the likelihood ratio of the contact against rigid impacts, with the noise's spectrum (a chi^2 drop),
    # and the same for each block with Tc fitted on the other: what verdict.score_candidate names it by
    return dict(groups=groups, k=2 if "impact_law" in groups else 1, params=params, errors=errors,
                signature="impact_shape", cv_gain=float(np.mean(gains)),
                shape_lr=float(table[0.0][0].sum() - table[Tc][0].sum()), shape_lr_cv=lr_cv,
                shape_limit=lambda named: _shortest_contact(ctx, shape, rigid, named, grid[-1]),
                impact_law_contact=il_contact)


def _impact_law_contact(ctx: Ctx, longest):
    """The contact duration (s, signed, within +-longest) that the impact law fits on the baseline's rigid
    impacts: {Tc_s, error_s, chi2_drop (from the baseline's impact law, same impacts and errors)}; None
    without an impact law."""
    if ctx.il is None:
        return None
    v_start, v_end, ok = ctx.flights()
    imp = ctx.imp
    approach = np.zeros(len(imp.t))
    approach[1:] = np.abs(imp.v_before[1:] - v_end)  # as impact_law_residuals: primary minus secondary before
    approach[0] = np.median(approach[1:]) if len(approach) > 1 else 0.0
    fitted = ctx.impact_law_rm_chi()  # the restitution the impact law fits, else the rig sheet's
    chi = fitted[1] if fitted is not None else float(ctx.rec.rig.restitution or 0.0)

    def flights_of(T):
        into, out = ext.contact_compliance_contact_wall_overshoot(approach, chi, T)
        return ctx.flights(overshoot=(into, out))

    T, g, err, _ = _impact_law_scan(ctx, -longest, longest, flights_of)
    if g is None:
        return None
    g0 = ctx.groups["impact_law"]  # (the scan keeps the baseline's impacts and their errors: g0.sigma)
    drop = float(np.sum((g0.r / g0.sigma) ** 2) - np.sum((g.r / g.sigma) ** 2))
    return {"Tc_s": float(T), "error_s": float(err), "chi2_drop": drop}


def _halves_chi2(im):
    """The local fits' whitened chi^2 summed over each cross-validation half of the impacts."""
    return np.array([np.sum(im.shape_chi2[im.impact_block == b]) for b in (0, 1)])


def _shortest_contact(ctx: Ctx, shape, rigid, named, longest, seed=0, steps=6):
    """The shortest contact this recording would have shown by its shape, on a grid of `steps` durations
    up to `longest`: a contact of duration T added at every fitted impact (impacts.contact_departure, the
    rigid fits' jumps) to the rigid fits themselves, with a realization of the recording's noise, then
    the two halves' likelihood ratios at T passing `named` (verdict.shape_names_contact); None if no
    duration of the grid does. (Not
    injected into the recording itself: its rigid fits have put each kink where the recording's own
    noise fits best, which a contact centred there does not undo; with noise drawn anew, a rigid fit
    takes up more of a contact by its kink's time than the ratio's noise-free value says.) rigid: the
    recording's rigid fits, shape(Tc, x): the whitened fits of x with contacts of duration Tc."""
    smooth = ctx.x.copy()
    smooth[rigid.shape_at] -= rigid.shape_r  # each window's rigid fit
    noise = ctx.noise.sample(len(ctx.x), np.random.default_rng(seed))
    for T in np.linspace(longest / steps, longest, steps):
        x = smooth + contact_departure(ctx.t, rigid.t, rigid.dv, T) + noise
        if named(_halves_chi2(shape(0.0, x)) - _halves_chi2(shape(T, x))):
            return float(T)
    return None


def _compliance_pulses(ctx: Ctx):
    """An accelerometer's contact: each impact's pulse refitted with a contact force of duration Tc and any
    shape over it (runtime/impulse_shape.py); cross-validated by fitting the duration and the shape on
    one half of the recording's impacts and scoring them on the other's."""
    if "impulse_shape" not in ctx.groups:
        return dict(group=None, note="too few impacts apart from their neighbours to fit the pulses' shape")
    P = ctx.pulses
    sigma2 = ctx.noise.accel.sigma**2 * P.dof_share
    per_sample = ctx.groups["impulse_shape"].n_eff / max(1, P.Y.size)
    fit = impulse_shape.best_contact(P, sigma2, per_sample)
    g0 = ctx.groups["impulse_shape"]  # the rigid fit's residuals
    gains = []
    for b in (0, 1):
        other = impulse_shape.best_contact(P, sigma2, per_sample, rows=P.block != b)
        r, _, _, _ = P.fit(other["Tc"], other["K"], shape=other["shape"], rows=P.block == b)
        gains.append(1 - math.sqrt(np.sum(r**2) / max(np.sum(g0.r[g0.block == b] ** 2), 1e-300)))
    g = impulse_group(P, fit["Tc"], ctx.noise.accel, K=fit["K"], shape=fit["shape"])
    dt, w = ctx.dt, ctx.coef["omega"]

    def limit_of(threshold):  # measured on the data: the shortest contact a forced fit rejects
        T = impulse_shape.shortest_seen(fit, threshold)
        return {} if T is None else {"Tc_s": T * dt, "Tc_nondim": T * dt * w}

    return dict(groups={"impulse_shape": g}, k=impulse_shape.parameters(P, fit), signature="impulse_shape",
                limit_of=limit_of, cv_gain=float(np.mean(gains)),
                params={"Tc_s": fit["Tc"] * dt, "Tc_nondim": fit["Tc"] * dt * w, "shape_modes": fit["K"]},
                errors={"Tc_s": fit["error"] * dt, "Tc_nondim": fit["error"] * dt * w})


FITTERS = {
    "secondary_friction": guide_drag.candidate,  # runtime/guide_drag.py
    "contact_compliance": candidate_compliance,
    "restitution_velocity": candidate_forms.candidate_restitution,
    "stick_slip": stick_slip.candidate,  # runtime/stick_slip.py
    "spring_nonlinearity": candidate_forms.candidate_spring,  # runtime/candidate_forms.py
    "clearance_asymmetry": candidate_asymmetry,
    "friction_higher_order": candidate_forms.candidate_friction,
    "track_friction": lambda c: _track_friction.candidate(c),  # runtime/track_friction.py
}
assert set(FITTERS) == set(EFFECT_IDS), "every effect of derivation/extensions.py needs a fitter"


def explain(effect, params, errors):
    def fmt(items):
        return ", ".join(f"{k} = {v:.4g}" + (f" +- {errors[k]:.2g}" if k in errors and np.isfinite(errors[k]) else "")
                         for k, v in items if isinstance(v, (int, float)))

    def read(k):  # a value read from the rig sheet (belt_speed_sheet_m_per_s), not a fitted ratio to it
        return "sheet" in k and "over_sheet" not in k

    ps = fmt((k, v) for k, v in params.items() if not read(k))
    sheet = fmt((k, v) for k, v in params.items() if read(k))
    if sheet:
        ps += f"; from the rig sheet: {sheet}"
    return f"left out: {EFFECTS[effect]['physics']}. Fitted: {ps}."

