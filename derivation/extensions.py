"""Physics the paper's model leaves out: candidate extensions for `impactdamper diagnose`.

Each Effect names one piece of physics, its parameters (non-dimensional, as the rest of the
model: forces in units of k x0, time in 1/omega, velocity in x0 omega) and the expressions that
change, written against derivation/model.py. Each is emitted into generated/extensions.py.

Where an effect adds a force to the primary in free flight, it is written as an extra term f on
the left of eq. (6), u'' + u + h(u') + f = 0, linear in the effect's parameters; its `features`
are the partial derivatives of f with respect to them (what a least-squares fit regresses on).

To add an effect: append an Effect to EFFECTS (and a fitter in runtime/diagnose.py's FITTERS).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from . import model

u, up = sp.symbols("u up", real=True)  # primary displacement from equilibrium, velocity
w = sp.Symbol("w", real=True)  # secondary velocity relative to the primary, y2 - y1
s, Tc = sp.symbols("s Tc", real=True)  # time from the start of a contact, contact duration
kmode = sp.Symbol("k", positive=True, integer=True)  # a contact pulse's shape mode
SIGN_SMOOTHING = sp.Rational(1, 100)  # tanh(w / 0.01) for sign(w): Coulomb drag without a jump


@dataclass(frozen=True)
class Effect:
    id: str
    physics: str  # what the paper's model leaves out, in one sentence
    group: str  # which residual it changes: free_flight, impact_law, impact_shape, walls or regime
    params: tuple  # ((symbol, description), ...)
    kernels: dict = field(default_factory=dict)  # name -> (args [(symbol, description)], [expressions], doc)


def _features(force, params):
    return [sp.diff(force, p) for p in params]


SPRING_ORDERS = range(2, 9)  # Chebyshev orders of the spring's correction (the linear part is the baseline's)
FRICTION_ORDERS = range(4, 11)  # orders beyond the cubic of eq. (4), which the baseline fits
CHEB_ARGS = [(u, "displacement"), (up, "velocity"), (w, "relative velocity of the secondary"),
             (sp.Symbol("centre", real=True), "centre of the scaled variable's range"),
             (sp.Symbol("half_range", real=True), "half its range: the recording's range maps to [-1, 1]")]


def _chebyshev_force(x, orders, name, keep):
    """f = sum_j a_j g_j(z), z = (x - centre) / half_range: a general smooth law on the recording's range.

    g_j is the Chebyshev T_j less its Taylor polynomial of degree `keep` at x = 0 (the equilibrium, or
    zero velocity): each g_j leaves what the baseline fits alone (the spring's equilibrium and
    stiffness, the friction's cubic series), so the fit cannot trade a linear part of the law against
    the displacement itself (with u in the basis the weak form is degenerate: on the blind tune half
    such a 'spring' explained 99.9 % of accelerometer recordings with a force 100 times k x0). The g_j
    of orders keep+1..P span exactly the polynomials x^(keep+1)..x^P; Chebyshev on the recording's
    range keeps their columns well conditioned."""
    centre, half = CHEB_ARGS[3][0], CHEB_ARGS[4][0]
    z = sp.Symbol("z", real=True)
    z0 = -centre / half  # x = 0
    coeffs = [sp.Symbol(f"{name}{j}", real=True) for j in orders]
    f = 0
    for a, j in zip(coeffs, orders):
        T = sp.expand(sp.chebyshevt(j, z))
        taylor = sum(sp.diff(T, z, m).subs(z, z0) * (z - z0) ** m / sp.factorial(m) for m in range(keep + 1))
        f += a * (sp.horner(T) - taylor).subs(z, (x - centre) / half)
    return f, coeffs, _features(f, coeffs)


def friction_higher_order():
    f, coeffs, feats = _chebyshev_force(up, FRICTION_ORDERS, "c", 3)
    return Effect("friction_higher_order", "friction beyond the cubic Taylor series of eq. (4): a smooth law of the "
                  "velocity u' with nothing up to the cubic at u' = 0 (Chebyshev orders 4 and up on the recording's "
                  "velocity range)", "free_flight",
                  tuple((a, f"coefficient of g_{j}(z), z the scaled velocity") for a, j in zip(coeffs, FRICTION_ORDERS)),
                  {"features": (CHEB_ARGS, feats, "d f / d(c4 .. c10): T_4 .. T_10 of the scaled velocity less their cubics at u' = 0")})


def spring_nonlinearity():
    f, coeffs, feats = _chebyshev_force(u, SPRING_ORDERS, "k", 1)
    return Effect("spring_nonlinearity", "a non-linear spring: restoring force u + f(u), f a smooth law of the "
                  "displacement with f(0) = f'(0) = 0 (Chebyshev orders 2 and up on the recording's range)", "free_flight",
                  tuple((a, f"coefficient of g_{j}(z), z the scaled displacement") for a, j in zip(coeffs, SPRING_ORDERS)),
                  {"features": (CHEB_ARGS, feats, "d f / d(k2 .. k8): T_2 .. T_8 of the scaled displacement less their tangents at u = 0")})


def secondary_friction():
    c, mu = sp.symbols("c_drag mu_drag", real=True)
    drag = c * w + mu * sp.tanh(w / SIGN_SMOOTHING)  # on the secondary, against its sliding on the guide
    # the guide is part of the primary: it feels the reaction, +drag on its right-hand side
    f = -drag
    return Effect("secondary_friction",
                  "drag on the loose mass's guide (viscous c w and dry mu sign(w), w = y2 - y1): the primary feels "
                  "the reaction between impacts", "free_flight",
                  ((c, "viscous drag coefficient (units k / omega)"), (mu, "dry drag force (units k x0)")),
                  {"features": ([(u, "displacement"), (up, "velocity"), (w, "relative velocity of the secondary")],
                                _features(f, (c, mu)), "d f / d(c_drag, mu_drag)"),
                   "secondary_acceleration": ([(w, "relative velocity"), (model.rm, "mass ratio m/M"),
                                               (c, "viscous drag"), (mu, "dry drag")], [-drag / model.rm],
                                              "y2'' of the secondary: drag / rm")})


def restitution_velocity():
    # chi(s) of the impact speed s, fitted nonparametrically: piecewise-linear between nodes at
    # quantiles of the recording's impact speeds (constant beyond the end nodes), one value per node.
    # The curve is sum_j chi_j hat_j(s); hat_j rises from node j-1 to node j and falls to node j+1.
    speed, lo, mid, hi, chi_s = sp.symbols("speed node_before node node_after chi_speed", real=True)
    hat = sp.Max(0, sp.Min((speed - lo) / (mid - lo), (hi - speed) / (hi - mid), 1))
    pre_p, pre_s = sp.symbols("pre_primary pre_secondary", real=True)
    post_p, post_s = model.impact_map(pre_p, pre_s, restitution=chi_s)
    return Effect("restitution_velocity", "a coefficient of restitution that depends on impact speed: chi(s), "
                  "a piecewise-linear curve through a few nodes at quantiles of the impact speeds", "impact_law",
                  ((chi_s, "restitution at this impact's speed, from the curve"),),
                  {"node_weight": ([(speed, "impact speed (clamped to the end nodes)"), (lo, "previous node"),
                                    (mid, "this node"), (hi, "next node")], [hat],
                                   "weight of this node's value at this speed (the weights sum to 1)"),
                   "impact_map": ([(pre_p, "primary velocity before"), (pre_s, "secondary velocity before"),
                                   (model.rm, "mass ratio m/M"), (chi_s, "restitution at this impact's speed")],
                                  [post_p, post_s], "(primary, secondary) velocity after")})


def contact_compliance():
    vapp, chi_c = sp.symbols("v_approach chi", real=True)
    # a half-sine contact force of duration Tc carrying a unit impulse: the velocity changes smoothly
    # over the contact instead of jumping, and the displacement follows the integral of that step
    pulse = sp.pi / (2 * Tc) * sp.sin(sp.pi * s / Tc)
    step = sp.integrate(pulse, (s, 0, s))
    ramp = sp.simplify(sp.integrate(step, (s, 0, s)))
    after = sp.simplify(ramp.subs(s, Tc) + (s - Tc))  # after the contact the full unit jump is in
    return Effect("contact_compliance", "compliant impacts of finite duration Tc instead of instantaneous ones",
                  "impact_shape", ((Tc, "contact duration (units 1/omega)"),),
                  {"contact_ramp_during": ([(s, "time since contact start"), (Tc, "contact duration")], [ramp],
                                           "displacement response to a unit velocity change, 0 <= s <= Tc"),
                   "contact_ramp_after": ([(s, "time since contact start"), (Tc, "contact duration")], [after],
                                          "the same for s > Tc (s - Tc/2)"),
                   # what an accelerometer sees: the velocity's part of the jump, whose difference over a sample
                   # interval is that interval's mean acceleration (1 after the contact)
                   "contact_velocity_during": ([(s, "time since contact start"), (Tc, "contact duration")], [step],
                                               "velocity response to a unit velocity change, 0 <= s <= Tc"),
                   # a contact force of any shape over the same duration: the half-sine's response plus
                   # modes that vanish at the contact's start and end (the jump stays the whole jump)
                   "contact_velocity_mode": ([(s, "time since contact start"), (Tc, "contact duration"),
                                              (kmode, "mode number 1, 2, ...")], [sp.sin(kmode * sp.pi * s / Tc)],
                                             "k-th correction to the velocity response, 0 <= s <= Tc"),
                   # what the impact law sees: the symmetric pulse acts as a rigid jump at its centre, Tc/2 after
                   # the secondary meets the wall and Tc/2 before it leaves; its flights, extended to that centre
                   # (where a rigid reconstruction puts them at the wall), lie beyond the wall by the approach
                   # speed (and the separation speed, chi times it) times Tc/2
                   "contact_wall_overshoot": ([(vapp, "approach speed, |primary - secondary| before"),
                                               (chi_c, "restitution"), (Tc, "contact duration")],
                                              [vapp * Tc / 2, chi_c * vapp * Tc / 2],
                                              "(flight in, flight out): position beyond the wall at the pulse's centre")})


def clearance_asymmetry():
    e = sp.Symbol("e", real=True)
    right, left = model.wall_gaps()
    return Effect("clearance_asymmetry", "walls not centred about the loose mass: the right wall at d0 + e, "
                  "the left at d0 - e", "walls", ((e, "offset of the walls (units x0)"),),
                  {"wall_gaps": ([(model.x1, "primary displacement"), (model.x2, "secondary displacement"),
                                  (model.d0, "half clearance"), (e, "wall offset")],
                                 [right + e, left - e], "(gap to right wall, gap to left wall)")})


def stick_slip():
    vb, s_st = sp.symbols("v_belt s_static", real=True)
    return Effect("stick_slip", "the mass reaches belt speed and sticks (slip velocity v_belt - u' = 0) until the "
                  "spring force exceeds static friction: the pure-slip assumption fails", "regime",
                  ((vb, "belt speed V0 / (x0 omega)"), (s_st, "static friction excess: release at u = s_static")),
                  {"slip_velocity": ([(up, "velocity"), (vb, "belt speed")], [vb - up], "slip velocity"),
                   "release_margin": ([(u, "displacement"), (s_st, "static level")], [s_st - u],
                                      "> 0 while static friction holds a stuck mass")})


def track_friction():
    # The slider sits at track position s = v_belt tau - u (units x0, up to a constant): the drive's
    # position minus the spring's extension. A track whose friction level varies along it (paper:
    # fibres, load, humidity) adds delta(s) (units k x0) to the friction: f = -delta(s), written about
    # s0 as the local level and gradient, delta0 + delta1 (s - s0). Non-stationary in time; a gradient
    # along the track also acts as a stiffness (its -delta1 * (-u) term).
    tau, vb, dl0, dl1, s0 = sp.symbols("tau v_belt delta0 delta1 s0", real=True)
    s_pos = vb * tau - u
    f = -(dl0 + dl1 * (s_pos - s0))
    args = [(u, "displacement"), (tau, "time"), (vb, "belt (drive) speed V / (x0 omega)")]
    return Effect("track_friction", "a friction level that varies along the track: the slider at track position "
                  "s = V t - X feels an extra friction delta(s), a non-stationary offset (and, through its gradient, "
                  "stiffness)", "free_flight",
                  ((dl0, "friction level at s0 (units k x0)"), (dl1, "its gradient along the track (units k)")),
                  {"track_position": (args, [s_pos], "track position s (units x0)"),
                   "features": (args + [(s0, "track position of the expansion")], _features(f, (dl0, dl1)),
                                "d f / d(delta0, delta1)"),
                   "force": (args + [(dl0, "level"), (dl1, "gradient"), (s0, "track position of the expansion")],
                             [f], "f, the extra term on the left of u'' + u + h(u') + f = 0")})


EFFECTS = [secondary_friction(), contact_compliance(), restitution_velocity(), stick_slip(), spring_nonlinearity(),
           clearance_asymmetry(), friction_higher_order(), track_friction()]
EFFECT_IDS = [e.id for e in EFFECTS]
