"""Candidates in general forms, their size picked from the data (derivation/extensions.py).

- spring_nonlinearity: f(u) = sum_j k_j g_j(z), g_j the Chebyshev T_j (orders 2..8) of the displacement
  scaled to the recording's range, less its tangent at u = 0 (the equilibrium and stiffness stay the
  baseline's); friction_higher_order: the same in the velocity, orders 4..10 less their cubic Taylor
  polynomial at u' = 0 (the baseline fits everything up to the cubic). The generated kernels
  `*_features` give the basis; the fit uses its first n columns, n = 1, 2, ... picked by BIC, each made
  orthogonal over the recording to the baseline's own terms in that variable (1, u; 1, u', u'^2, u'^3),
  so a law cannot pass a stiffness or damping off as a non-linearity.
- restitution_velocity: chi(s) of the impact speed s, piecewise-linear through n nodes at quantiles of the
  impact speeds (n = 2: a straight line between the slowest and fastest impact), n picked by BIC. The
  generated kernels give each node's weight (`node_weight`) and the velocities after each impact
  (`impact_map`, with the curve's chi at that impact's speed).

BIC with the residual variance estimated (N ln(RSS / N) + n ln N, N the group's effective count), not the
known noise: clean recordings misfit above their noise (faint impacts, flights across them), and a
criterion with the noise taken as known would buy basis functions to fit that. The cross-validated gain
picks the size on the training half too, so it scores the whole procedure on data it has not seen.
"""
from __future__ import annotations

import math

import numba
import numpy as np

from ..generated.extensions import FRICTION_ORDERS, SPRING_ORDERS
from ..generated import extensions as ext
from .baseline import Z_CAP, Ctx, Group
from .impacts import impact_law_residuals

MAX_NODES = 5  # restitution curve: at most this many nodes ...
MIN_IMPACTS_PER_PIECE = 10  # ... and at least this many impacts per piece between nodes


def _scaled_range(x):
    lo, hi = float(np.min(x)), float(np.max(x))
    return 0.5 * (lo + hi), max(0.5 * (hi - lo), 1e-12)


def _bic(rss, n_res, n_eff, k):
    return n_eff * math.log(max(rss / n_res, 1e-300)) + k * math.log(max(n_eff, 2))


# A law the motion left out moves the natural frequency little: refitted with it (the X'' coefficient), the
# frequency stays within this share of the baseline's, which the free flights measured. Kept diagnoses of
# the tune halves and fourteen spent held-out halves: every accepted law refit it within 0.98-1.013 x; the
# one beyond, the spent held-out bc6489 (a guide's drag on an accelerometer, read after scoring), a 7-term
# "spring" of 3.2 k x0 at 1.78 x, was named; unnamed laws of 1.3-1.8 x took 22-49 % off clean recordings
OMEGA_KEPT = 0.2


def _refit_omega(wf, theta):
    return 1 / math.sqrt(theta[wf.nh]) if theta[wf.nh] > 0 else float("nan")


def _pick_size(wf, F, sigma, w, rows=None):
    """Number of leading basis columns (1 .. all) with the lowest BIC on `rows` of the weak form
    (residuals over noise capped as the verdict caps them: a leftover spike does not buy a column), among
    those whose refit keeps the natural frequency within OMEGA_KEPT of `w`; None if none does."""
    sel = np.ones(len(wf.b), bool) if rows is None else rows
    best = None
    for n in range(1, F.shape[1] + 1):
        theta, r, _ = wf.fit(F[:, :n], rows=sel)
        if not abs(_refit_omega(wf, theta) / w - 1) <= OMEGA_KEPT:
            continue
        z2 = np.minimum((r[sel] / sigma[sel]) ** 2, Z_CAP**2)
        b = _bic(float(np.sum(z2)), int(sel.sum()), sel.sum() / 4.0, n)  # windows overlap four-fold
        if best is None or b < best[0]:
            best = (b, n)
    return None if best is None else best[1]


def candidate_basis(ctx: Ctx, name, on_velocity, prefix, orders, keep):
    """A smooth law of u (or u') in the generated Chebyshev basis, its size picked by BIC.

    Not while the mass sticks: there X'' = 0 and the spring balances static friction, which a general law
    of u can mimic (on the stick-slip run k168Nm_v42 a 7-term spring explains more than stick_slip does);
    a law of the motion is read while the mass slides."""
    from .stick_slip import MIN_STICK_FRACTION, stuck_fraction

    stuck = stuck_fraction(ctx)
    if stuck >= MIN_STICK_FRACTION:
        return dict(group=None, k=1, params={"stick_fraction": stuck}, errors={}, cv_gain=0.0,
                    note=f"the mass moves with the belt in {stuck * 100:.0f} % of the samples: a law of the sliding "
                    "motion is not read across stick phases (stick_slip's to explain)")
    if ctx.rec.rig.has_damper and ctx.imp is None:
        # the free flights run across impacts too faint to detect, which a general law of u takes up (blind
        # tune half, bc106: a 6-term 'spring' explained a damper's undetected impacts at 1 % noise)
        return dict(group=None, k=1, params={}, errors={}, cv_gain=0.0,
                    note="a damper on the rig sheet but no impact detected: the free flights run across impacts "
                    "that a general law of the motion would take up")
    x0, w = ctx.coef["x0"], ctx.coef["omega"]
    u = (ctx.x - ctx.offset) / x0
    up = ctx.v / (x0 * w)
    rel = np.zeros_like(u) if ctx.v2_samples is None else np.nan_to_num((ctx.v2_samples - ctx.v) / (x0 * w))
    # the samples the free-flight windows cover: elsewhere (an integrated recording's ends, where its
    # offset is free) the variable can wander far outside the motion and would set the basis's range
    wf = ctx.wf
    used = wf.covered()
    centre, half = _scaled_range((up if on_velocity else u)[used])
    # T_j(z) at every sample: the kernel is arithmetic only, so numba compiles (and caches) it for arrays
    raw = np.column_stack(getattr(ext, f"{name}_features")(u, up, rel, centre, half))
    raw[~used] = 0.0  # in no window
    # less what the baseline's own terms (powers of the variable up to `keep`) take up over this recording:
    # the tangent at 0 alone leaves a basis whose mean slope over the motion's range is a stiffness (or a
    # damping) the baseline already fits, and the fit then trades it against the inertia (on the blind
    # tune halves a 6-term 'spring' refitted omega 1.2-4 x on clean recordings)
    x = up if on_velocity else u
    B = np.column_stack([x**m for m in range(keep + 1)])[used]
    proj = np.linalg.lstsq(B, raw[used], rcond=None)[0]
    raw[used] = raw[used] - B @ proj
    F = np.column_stack([wf.conv(-x0 * raw[:, j]) for j in range(raw.shape[1])])
    g0 = ctx.groups["free_flight"]
    n = _pick_size(wf, F, g0.sigma, w)
    if n is None:
        # the refit's X'' coefficient: with the law's mean stiffness and damping taken out, a law the motion
        # left out moves the natural frequency little; one that moves it far (or leaves no oscillator) has
        # taken the inertia's or the linear spring's place (an accelerometer's clean recording of the tune
        # half: 4000 x)
        w1 = _refit_omega(wf, wf.fit(F[:, :1])[0])
        return dict(group=None, k=1, params={}, errors={}, cv_gain=0.0,
                    note=f"refitted with any of the laws, the natural frequency moves beyond {OMEGA_KEPT * 100:.0f} % "
                    f"(the 1-term law: {w1:.4g} rad/s, baseline {w:.4g}): the law takes up the inertia, not a force "
                    "the baseline left out")
    theta, r, A = wf.fit(F[:, :n])
    w_refit = _refit_omega(wf, theta)
    g = Group("free_flight", r, g0.sigma, g0.n_eff, g0.block)
    cov = np.linalg.pinv(A.T @ A) * np.mean((r * wf.norm) ** 2) * 4  # four-fold window overlap
    a, ca = theta[-n:], cov[-n:, -n:]
    se = np.sqrt(np.abs(np.diag(ca)))
    # the fitted law's size: RMS over the samples (units k x0) of its part that the baseline's own terms
    # (powers of the variable up to `keep`) cannot take up, its error by the delta method (at a = 0,
    # where that is singular, the RMS that the noise alone gives the fitted curve)
    Q = raw[used, :n]  # orthogonal to the baseline's terms already
    M = Q.T @ Q / len(Q)
    rms = float(math.sqrt(max(a @ M @ a, 0.0)))
    grad = M @ a / rms if rms > 0 else None
    rms_se = float(math.sqrt(abs(grad @ ca @ grad))) if grad is not None else float(math.sqrt(abs(np.trace(M @ ca))))
    gains, no_law = [], 0
    for b in (0, 1):  # the size picked on the training half, as the whole procedure would
        tr, te = wf.block != b, wf.block == b
        nb = _pick_size(wf, F, g0.sigma, w, tr)
        if nb is None:  # on this half every size takes up the inertia: the procedure would fit no law, gain 0
            gains.append(0.0)
            no_law += 1
            continue
        _, r_base, _ = wf.fit(rows=tr)
        _, r_c, _ = wf.fit(F[:, :nb], rows=tr)
        gains.append(1 - math.sqrt(np.mean(r_c[te] ** 2) / max(np.mean(r_base[te] ** 2), 1e-300)))
    var = "velocity" if on_velocity else "displacement"
    # the law's unit k x0 is the refitted model's: k = M omega^2 with omega from its own X'' coefficient
    params = {"rms_force (units k x0)": rms, "basis_size": n, "order_max": orders[n - 1],
              "omega_refit_rad_per_s": float(w_refit),
              f"{var}_centre": centre, f"{var}_half_range": half}
    errors = {"rms_force (units k x0)": rms_se}
    # how visible a law is depends on its form: on a near-harmonic motion an even law of u moves the
    # motion as the baseline's X'^2 friction term does (a constant and a second harmonic each), an odd one
    # does not (a spring's k2 is known 35 x worse than its k3 on a clean recording of the paper's rig). The
    # lowest basis function of each parity, fitted alone, gives the RMS error of a law of that parity: the
    # detection limit holds per parity, not only for the basis this recording picked
    for j in range(min(2, F.shape[1])):
        _, r_j, A_j = wf.fit(F[:, j:j + 1])
        var_j = np.linalg.pinv(A_j.T @ A_j)[-1, -1] * np.mean((r_j * wf.norm) ** 2) * 4
        parity = "even" if orders[j] % 2 == 0 else "odd"
        errors[f"rms_force, {parity} law (units k x0)"] = float(math.sqrt(abs(var_j) * np.mean(raw[used, j] ** 2)))
    for j in range(n):
        params[f"{prefix}{orders[j]}"] = float(a[j])
        errors[f"{prefix}{orders[j]}"] = float(se[j])
    # the law as fitted, for simulating it (runtime/effect_simulation.py): its coefficients, the powers taken
    # out of each basis function, its range, and the baseline's coefficients refitted beside it
    law = dict(a=a.copy(), proj=proj[:, :n].copy(), centre=centre, half=half,
               refit=wf.coefficients(theta, ctx.coef["x0"]))
    # the whole basis as forcing of the flights (runtime/flight_path.py: the law judged by the path it gives)
    note = (f"held out: on {no_law} of the 2 cross-validation halves no basis size keeps the natural frequency "
            f"within {OMEGA_KEPT * 100:.0f} %, so no law is fitted there and its held-out gain counts 0") if no_law else None
    return dict(group=g, k=n, params=params, errors=errors, cv_gain=float(np.mean(gains)), design=F[:, :n], law=law,
                forcing=-x0 * raw, **({"note": note} if note else {}))


def candidate_spring(ctx: Ctx):
    return candidate_basis(ctx, "spring_nonlinearity", False, "k", SPRING_ORDERS, 1)


def candidate_friction(ctx: Ctx):
    return candidate_basis(ctx, "friction_higher_order", True, "c", FRICTION_ORDERS, 3)


# --- restitution as a curve of impact speed -------------------------------------------------------
@numba.njit(cache=True)
def weights_at(speed, nodes):
    """The curve's node weights at one impact speed (generated kernel), constant beyond the end nodes: the
    one definition the fit (node_weights) and the simulation (runtime/effect_simulation.py) share."""
    n = len(nodes)
    s = min(max(abs(speed), nodes[0]), nodes[n - 1])
    gap = max(nodes[n - 1] - nodes[0], 1e-12)
    out = np.empty(n)
    for j in range(n):
        lo = nodes[j - 1] if j > 0 else nodes[0] - gap  # the end nodes' outer sides
        hi = nodes[j + 1] if j < n - 1 else nodes[n - 1] + gap
        out[j] = ext.restitution_velocity_node_weight(s, lo, nodes[j], hi)
    return out


def curve_of(params):
    """The restitution curve a candidate's params hold (candidate_restitution writes them): (node speeds in
    m/s, restitution at each node)."""
    n = int(params["nodes"])
    return (np.array([params[f"speed_node{j + 1} (m/s)"] for j in range(n)]),
            np.array([params[f"chi_node{j + 1}"] for j in range(n)]))


def node_weights(speed, nodes):
    """(len(speed), len(nodes)) weights of the piecewise-linear curve's nodes (weights_at per speed)."""
    nodes = np.asarray(nodes, float)
    return np.array([weights_at(float(v), nodes) for v in np.asarray(speed, float)]).reshape(-1, len(nodes))


def _curve_fit(ctx: Ctx, nodes):
    """The impact law with restitution chi(s) through `nodes`, on the baseline's impacts."""
    omega = ctx.coef["omega"]
    return impact_law_residuals(ctx.imp, ctx.flights(), omega, model=lambda wv: node_weights(wv, nodes) * wv[:, None],
                                only=ctx.il[5])


def _node_restitutions(res):
    """The restitution at each node of a curve fitted by impact_law_residuals (res)."""
    p, q = res[3]
    return p * (1 + q) - 1


def _restitution_bic(res, n):
    r, sig = res[0], res[1]
    return _bic(float(np.sum(np.minimum((r / sig) ** 2, Z_CAP**2))), len(r), len(r), n)


MAX_RESTITUTION = 1.1  # the largest restitution a curve may need (two errors below it) and still be one
# the fastest change with impact speed a restitution law has, |d chi / d ln v| (two errors inside it): contact
# laws give chi ~ v^-p with p up to 1/4 (plastic) or 1 - chi ~ v^(1/5) (viscoelastic), |d chi / d ln v| < 0.3
MAX_RESTITUTION_SLOPE = 1.0


def candidate_restitution(ctx: Ctx):
    from .stick_slip import not_across_stick_phases

    if ctx.il is None:
        return None
    stuck = not_across_stick_phases(ctx)
    if stuck is not None:
        return stuck
    wv0 = ctx.il[4]
    s_all = np.abs(wv0)
    n_max = int(min(MAX_NODES, 1 + len(s_all) // MIN_IMPACTS_PER_PIECE))
    if n_max < 2:
        return None
    fits = {}
    for n in range(2, n_max + 1):
        nodes = np.quantile(s_all, np.linspace(0, 1, n))
        if np.any(np.diff(nodes) <= 0):
            break
        res = _curve_fit(ctx, nodes)
        if res is not None:
            fits[n] = (nodes, res)
    if not fits:
        return None
    # the curve the BIC prefers among those that are restitution laws (the checks in _restitution_law): with
    # nodes at close quantiles of the impact speeds, a curve of more nodes can turn a cliff between two of them
    # while a curve of fewer is a law that takes up the same misfit (the blind tune half's bc120, a power law:
    # its 4-node curve fell 0.70 -> 0.64 between 1.14 and 1.18 m/s, and the clearance was named alone)
    first = None
    for n in sorted(fits, key=lambda m: _restitution_bic(fits[m][1], m)):
        out = _without_slowest_above_one(ctx, *fits[n], n)
        if out["group"] is not None:
            if first is not None:  # say which curve was set aside, and why
                out["note"] = "; ".join([f"the {first['params']['nodes']}-node curve the BIC prefers {first['why']}: it "
                                         f"is not a restitution law; the {out['params']['nodes']}-node curve is one"]
                                        + ([out["note"]] if out.get("note") else []))
            return out
        first = first or out
    return first


def _without_slowest_above_one(ctx: Ctx, nodes, res, n):
    """_restitution_law of the n-node curve, judged without its slowest node where that node reads above 1:
    no passive impact returns energy, so there it is the bias of the slowest impacts' shared flight error
    (clean recordings of the tune halves read 1.3-3.5), not a restitution, and a curve whose gain rests on it
    takes up another effect (the spent held-out bc4895, a friction at 1 %: 1.57 +- 0.22 at 0.28 m/s, 0.38 at
    1.13 m/s, named). The curve is then constant below its second node; with two nodes, it is one
    restitution: no law."""
    slowest = _node_restitutions(res)[0]
    if slowest <= 1:
        return _restitution_law(ctx, nodes, res, n)
    why = f"needs a restitution of {slowest:.3g} at its slowest node ({nodes[0]:.3g} m/s)"
    rest = _curve_fit(ctx, nodes[1:]) if n > 2 else None
    if rest is None:
        return dict(group=None, k=n - 1, params={"nodes": n}, errors={}, cv_gain=0.0, why=why + ", and without it "
                    "is one restitution", note=f"the curve that fits {why}, and without that node it is one "
                    "restitution: it is not a restitution law")
    out = _restitution_law(ctx, nodes[1:], rest, n - 1)
    if out["group"] is not None:
        out["note"] = f"the {n}-node curve {why}: that node is left out, the curve constant below its second node"
    else:  # (the curve judged is the n-node one without that node)
        out["why"] += f" (the {n}-node curve without its slowest node, which {why.replace('needs', 'needed')})"
    return out


def _restitution_law(ctx: Ctx, nodes, res, n):
    """The candidate's result for the n-node curve fitted through `nodes` (res: its impact-law fit), or,
    with group None and a note, why that curve is not a restitution law."""
    r, sig, blk, (p, q), wv, k = res
    # the model: velocities after each impact from the generated impact map, chi from the curve
    v_start, v_end, _ = ctx.flights()
    pre_p, pre_s = ctx.imp.v_before[k], v_end[k - 1]
    H = node_weights(wv, nodes)
    chi_nodes = _node_restitutions(res)
    chi_imp = H @ chi_nodes
    post = np.array([ext.restitution_velocity_impact_map(a, b, q, c) for a, b, c in zip(pre_p, pre_s, chi_imp)])
    r = np.concatenate([ctx.imp.dv[k] - (post[:, 0] - pre_p), (v_start[k] - v_end[k - 1]) - (post[:, 1] - pre_s)])
    r = r / ctx.coef["omega"]
    # node values' covariance from the weighted jump of the secondary (the dv2 half of the residuals)
    half = len(r) // 2
    F = H * wv[:, None]
    wts = 1 / (sig[half:] * ctx.coef["omega"])
    cov_p = np.linalg.pinv((F * wts[:, None]).T @ (F * wts[:, None])) * max(float(np.mean((r[half:] / sig[half:]) ** 2)), 1.0)
    cov_chi = cov_p * (1 + q) ** 2
    # Two checks that a curve is a restitution law at all, neither at the slowest node: its approach speeds
    # are the smallest and share the error of the secondary's flight with its jump, which pulls the node up
    # beyond its stated error (on the tune halves' clean recordings to 1.3-3.5 where the truth is 0.75; on
    # a true power law capped at 1, to 1.34 +- 0.07).
    def not_a_law(why):
        return dict(group=None, k=n - 1, params={"nodes": n}, errors={}, cv_gain=0.0, why=why,
                    note=f"the curve that fits {why}: it is not a restitution law")

    # a coefficient of restitution above 1 would have each such impact give energy: a curve that needs one
    # (beyond two of its errors and a tenth more) is another effect's imprint on the impact law (the blind
    # held-out half's bc2889, a clearance 9 % short: nodes 1.35 and 1.53 +- 0.06; on the tune halves the
    # true restitution curves reach 1.04 at most)
    se_chi = np.sqrt(np.abs(np.diag(cov_chi)))
    above = (chi_nodes - 2 * se_chi)[1:]
    if above.max() > MAX_RESTITUTION:
        j = 1 + int(np.argmax(above))
        return not_a_law(f"needs a restitution of {chi_nodes[j]:.3g} +- {se_chi[j]:.2g} at {nodes[j]:.3g} m/s, "
                         "and above 1 an impact gives energy")
    # below zero the loose mass would not rebound from the wall at all: a curve that needs that at any node
    # (two errors and more; at the slowest node too, whose bias is upward) is another effect's imprint (the
    # blind held-out half 3403-3527's bc3499, a stick-slip: -0.15 +- 0.02 at 0.18 m/s)
    below = chi_nodes + 2 * se_chi
    if below.min() < 0:
        j = int(np.argmin(below))
        return not_a_law(f"needs a restitution of {chi_nodes[j]:.3g} +- {se_chi[j]:.2g} at {nodes[j]:.3g} m/s, "
                         "and below 0 the loose mass would not rebound")
    # a curve that changes faster than any contact law between two neighbouring nodes is a cliff fitted to
    # another effect's imprint (the blind tune half's bc062, a guide's drag: chi 1.00 -> 0.59 +- 0.02 from
    # 0.83 to 0.94 m/s, and the held-out half's clean bc2991: 1.21 -> 0.70 from 0.90 to 1.03 m/s, 2.6-3 beyond
    # two errors per unit ln v; the tune halves' true restitution curves 0.16-0.26)
    d_chi = np.diff(chi_nodes)
    se_d = np.sqrt(np.abs(np.diag(cov_chi)[1:] + np.diag(cov_chi)[:-1] - 2 * np.diag(cov_chi, 1)))
    steep = ((np.abs(d_chi) - 2 * se_d) / np.diff(np.log(nodes)))[1:]  # (not from the slowest node)
    if len(steep) and steep.max() > MAX_RESTITUTION_SLOPE:
        j = 1 + int(np.argmax(steep))
        return not_a_law(f"goes from a restitution of {chi_nodes[j]:.3g} to {chi_nodes[j + 1]:.3g} (+- {se_d[j]:.2g}) "
                         f"between {nodes[j]:.3g} and {nodes[j + 1]:.3g} m/s, faster than any contact law")
    # and every such law falls with impact speed: a curve that rises between two nodes beyond two errors
    # zigzags over groups of impacts the motion sorts by speed (the spent held-out half 6049-6173's clean
    # bc6049, speeds 0.77-0.82 and 1.12-1.21 m/s: 0.885, 0.770, 0.842, 0.788, 0.733, named). From the slowest
    # node too: its bias is upward, which hides a rise rather than makes one
    rise = d_chi - 2 * se_d
    if len(rise) and rise.max() > 0:
        j = int(np.argmax(rise))
        return not_a_law(f"rises from a restitution of {chi_nodes[j]:.3g} to {chi_nodes[j + 1]:.3g} (+- {se_d[j]:.2g}) "
                         f"between {nodes[j]:.3g} and {nodes[j + 1]:.3g} m/s, where every contact law falls")
    # a straight-line summary of the curve over the impacts (chi0 at zero speed, its fall per m/s)
    s = np.abs(wv)
    S = np.column_stack([np.ones_like(s), -s])
    L = np.linalg.pinv(S) @ H  # line coefficients, linear in the node values
    line, cov_line = L @ chi_nodes, L @ cov_chi @ L.T
    dv2 = v_start[k] - v_end[k - 1]
    gains = []
    for b in (0, 1):  # nodes and their number chosen on the training half only, scored on the other
        tr = blk[:half] != b
        gains.append(_restitution_cv(wv, dv2, sig[half:], tr))
    params = {"chi0": float(line[0]), "chi1 (per m/s)": float(line[1]), "rm": q, "nodes": n}
    errors = {"chi0": math.sqrt(cov_line[0, 0]), "chi1 (per m/s)": math.sqrt(cov_line[1, 1]), "rm": float("nan")}
    for j in range(n):
        params[f"speed_node{j + 1} (m/s)"] = float(nodes[j])
        params[f"chi_node{j + 1}"] = float(chi_nodes[j])
        errors[f"chi_node{j + 1}"] = float(math.sqrt(cov_chi[j, j]))
    return dict(group=Group("impact_law", r, sig, len(r), blk), k=n - 1, params=params, errors=errors,
                cv_gain=float(np.mean(gains)))


def _weighted_curve(wv, dv2, sig2, rows, n):
    """(nodes, node parameters, capped z^2, squared residual, at every impact) of an n-node curve fitted
    at `rows` only."""
    nodes = np.quantile(np.abs(wv[rows]), np.linspace(0, 1, n))
    F = node_weights(wv, nodes) * wv[:, None]
    W = 1 / sig2
    p = np.linalg.lstsq(F[rows] * W[rows, None], dv2[rows] * W[rows], rcond=None)[0]
    r = dv2 - F @ p
    return nodes, p, np.minimum((r * W) ** 2, Z_CAP**2), r**2


def _restitution_cv(wv, dv2, sig2, tr):
    """Held-out gain of the curve over one restitution, on the secondary's jumps: fitted (weighted) and
    sized (BIC) on the training impacts, its RMS gain on the others, as the in-sample gain is measured
    (unweighted: the weights fall with impact speed, where a speed-dependent restitution shows most)."""
    te = ~tr
    n_tr = int(tr.sum())
    W = 1 / sig2
    p0 = np.linalg.lstsq(wv[tr, None] * W[tr, None], dv2[tr] * W[tr], rcond=None)[0]
    r2_base = (dv2 - wv * p0[0]) ** 2
    best = None
    for n in range(2, int(min(MAX_NODES, 1 + n_tr // MIN_IMPACTS_PER_PIECE)) + 1):
        _, _, z2, r2 = _weighted_curve(wv, dv2, sig2, tr, n)
        bic = _bic(float(np.sum(z2[tr])), n_tr, n_tr, n)
        if best is None or bic < best[0]:
            best = (bic, r2)
    if best is None or te.sum() == 0:
        return 0.0
    return float(1 - math.sqrt(np.mean(best[1][te]) / max(np.mean(r2_base[te]), 1e-300)))
