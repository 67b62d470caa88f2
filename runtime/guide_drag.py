"""The `secondary_friction` candidate for `diagnose`: drag of the loose mass on its guide.

Physics in derivation/extensions.py (`secondary_friction`: viscous c w and dry mu sign(w) on the
secondary, w its velocity relative to the primary; the primary feels the reaction). Here its flights
are integrated under the drag with the generated kernel (runtime/impacts._dragged_flights) and the
impact law refitted, the drag's form (dry, viscous or both) the one the impact law's BIC prefers;
runtime/rivals.py fits it together with a wrong clearance, which moves the same flights.
"""
from __future__ import annotations

import math

import numpy as np

from .baseline import Ctx, Group
from .impacts import _dragged_flights, impact_law_residuals


def drag_to_nd(ctx: Ctx):
    """A Coulomb coefficient mu of the guide's drag in the model's units (mu g m / (k x0))."""
    rig = ctx.rec.rig
    return rig.secondary_mass_kg * 9.81 / (rig.spring_stiffness_N_per_m * ctx.coef["x0"])


def dragged_flights(ctx: Ctx, mu, clearance_scale=1.0, ok=None, c=0.0):
    """The secondary's flights (start and end velocities, and the valid mask ok, default the baseline's)
    under a drag on its guide, dry mu (Coulomb coefficient) and viscous c (c / (m omega)), the clearance
    scaled: the drag depends on the secondary's velocity relative to the primary's, which changes along a
    flight (and can make the secondary ride with the guide), so each flight is integrated and shot."""
    x0w = ctx.coef["x0"] * ctx.coef["omega"]
    half = ctx.half_clearance * clearance_scale
    pos = ctx.imp.x + np.where(ctx.imp.wall > 0, half, -half)
    vs, ve = np.empty(len(pos) - 1), np.empty(len(pos) - 1)
    # viscous c w on the secondary in units k / omega: c / (m omega) times m omega^2 / k = rm
    _dragged_flights(ctx.imp.t, pos, ctx.t[0], ctx.dt, ctx.v, ctx.rm, c * ctx.rm, mu * drag_to_nd(ctx), x0w,
                     x0w * ctx.coef["omega"], vs, ve)
    return vs, ve, ctx.flights()[2] if ok is None else ok


MAX_VISCOUS_DRAG = 2.0  # c / (m omega): the secondary's relative velocity decays by e^-2 per radian of flight
DRAG_FORMS = ("dry", "viscous")


def drag_law(form, q):
    """dragged_flights' mu and c of a drag of this form and strength q (mu, or c / (m omega))."""
    return {"mu": q, "c": 0.0} if form == "dry" else {"mu": 0.0, "c": q}


def _drag_both(ctx: Ctx, ok, start):
    """Dry and viscous drag together, fitted from `start` (mu, c): (mu, c), the refitted group, their
    standard errors (a numerical Hessian of the chi^2), the cross-validated gain (fitted on one block of
    impacts, scored on the other, both ways); the group None when the flights give no impact law."""
    from scipy.optimize import minimize

    omega, only0, sig0 = ctx.coef["omega"], ctx.il[5], ctx.il[1]
    bounds = [(0.0, 1.0), (0.0, MAX_VISCOUS_DRAG)]

    def residuals(p):
        res = impact_law_residuals(ctx.imp, dragged_flights(ctx, p[0], ok=ok, c=p[1]), omega, only=only0)
        return None if res is None or len(res[0]) != len(sig0) else res

    def chi2(p, blk=None):
        res = residuals(np.clip(p, [b[0] for b in bounds], [b[1] for b in bounds]))
        if res is None:
            return 1e300
        sel = slice(None) if blk is None else res[2] == blk
        return float(np.sum((res[0][sel] / sig0[sel]) ** 2))

    def fit(blk=None):
        return minimize(lambda p: chi2(p, blk), start, method="L-BFGS-B", bounds=bounds,
                        options={"eps": 1e-4}).x

    p = fit()
    res = residuals(p)
    if res is None:
        return p, None, (float("nan"), float("nan")), 0.0
    h = np.array([1e-3, 2e-3])
    H = np.empty((2, 2))
    for i in range(2):
        for j in range(2):
            ei, ej = np.eye(2)[i] * h[i], np.eye(2)[j] * h[j]
            H[i, j] = (chi2(p + ei + ej) - chi2(p + ei - ej) - chi2(p - ei + ej) + chi2(p - ei - ej)) / (4 * h[i] * h[j])
    try:
        cov = 2 * np.linalg.inv(H)
        err = tuple(float(math.sqrt(v)) if v > 0 else float("nan") for v in np.diag(cov))
    except np.linalg.LinAlgError:
        err = (float("nan"), float("nan"))
    gains = []
    for b in (0, 1):
        pb = fit(1 - b)
        gains.append(1 - math.sqrt(chi2(pb, b) / max(chi2(np.zeros(2), b), 1e-300)))
    return p, Group("impact_law", res[0], sig0, len(res[0]), res[2]), err, float(np.mean(gains))


def candidate(ctx: Ctx):
    """Drag on the secondary's guide: its flights decelerate relative to the primary, by a dry (mu g) or a
    viscous (c w / m) drag or both, the form the impact law's BIC prefers."""
    from .candidates import NO_LAW, _impact_law_at, _impact_law_scan, candidate_free_flight

    if ctx.il is None:
        return None
    to_nd = drag_to_nd(ctx)
    ok = ctx.flights()[2]
    fits = {}
    for form, hi in zip(DRAG_FORMS, (1.0, MAX_VISCOUS_DRAG)):
        fits[form] = _impact_law_scan(ctx, 0.0, hi, lambda q, form=form: dragged_flights(ctx, ok=ok, **drag_law(form, q)))
    usable = {f: r for f, r in fits.items() if r[1] is not None}
    if not usable:
        return dict(group=None, k=1, params={}, errors={}, cv_gain=0.0, note=NO_LAW)
    form = min(usable, key=lambda f: float(np.sum(usable[f][1].z2)))
    q, g, err, cv = usable[form]
    start = np.array([q, 0.0] if form == "dry" else [0.0, q])
    pb, gb, eb, cvb = _drag_both(ctx, ok, start)
    logn = math.log(max(len(g.r), 2))
    both = gb is not None and float(np.sum(gb.z2)) + 2 * logn < float(np.sum(g.z2)) + logn

    def keyed(**by_form):  # a drag's values under their reported names: as fitted, and in model units
        out = {}
        if "dry" in by_form:
            out.update(mu=by_form["dry"], mu_drag=by_form["dry"] * to_nd)
        if "viscous" in by_form:
            out.update(c_over_m_omega=by_form["viscous"], c_drag=by_form["viscous"] * ctx.rm)
        return out

    if both:
        g, cv, k_il = gb, cvb, 2
        params, errors = keyed(dry=pb[0], viscous=pb[1]), keyed(dry=eb[0], viscous=eb[1])
    else:
        k_il = 1
        params = keyed(**{form: q})
        # the other form's error too: a detection limit for each form of drag
        errors = keyed(**{form: err}) | keyed(**{f: r[2] for f, r in usable.items() if f != form})
    groups = {"impact_law": g}
    # the guide is part of the primary: between impacts it feels the reaction of the same drag
    ff = candidate_free_flight(ctx, "secondary_friction", ("c_drag", "mu_drag"), True)
    if ff is not None:
        groups["free_flight"] = ff["group"]
        params.update({"c_drag (free flight)": ff["params"]["c_drag"], "mu_drag (free flight)": ff["params"]["mu_drag"]})
        errors.update({"c_drag (free flight)": ff["errors"]["c_drag"], "mu_drag (free flight)": ff["errors"]["mu_drag"]})
    # the impact law refitted on the dragged flights, for simulating the drag: the baseline's chi took up the
    # flights' slowing (the spent held-out bc4851, a viscous drag fitted to 10 %: chi 0.65 against the
    # truth's 0.76; simulated with both, the drag and the low chi quenched the motion to a fifth)
    law = _impact_law_at(ctx, dragged_flights(ctx, params.get("mu", 0.0), ok=ok, c=params.get("c_over_m_omega", 0.0)))
    # judged where the drag itself shows, the secondary's flights (the impact law): the primary's reaction
    # between impacts is rm times smaller, and its free flights misfit by the calibration as much (the spent
    # held-out bc5683: its clean replicates' 0.9-2.1 x noise, the recording's 1.44)
    return dict(groups=groups, k=k_il + (2 if ff is not None else 0), params=params, errors=errors, cv_gain=cv,
                law=law, signature="impact_law")
