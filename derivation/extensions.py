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


def friction_higher_order():
    d4, d5 = sp.symbols("delta4 delta5", real=True)
    f = d4 * up**4 + d5 * up**5
    return Effect("friction_higher_order", "friction beyond the cubic Taylor series of eq. (4): terms in u'^4, u'^5",
                  "free_flight", ((d4, "coefficient of u'^4"), (d5, "coefficient of u'^5")),
                  {"features": ([(u, "displacement"), (up, "velocity"), (w, "relative velocity of the secondary")],
                                _features(f, (d4, d5)), "d f / d(delta4, delta5)")})


def spring_nonlinearity():
    k2, k3 = sp.symbols("kappa2 kappa3", real=True)
    f = k2 * u**2 + k3 * u**3
    return Effect("spring_nonlinearity", "a non-linear spring: restoring force u + kappa2 u^2 + kappa3 u^3",
                  "free_flight", ((k2, "quadratic spring coefficient"), (k3, "cubic spring coefficient")),
                  {"features": ([(u, "displacement"), (up, "velocity"), (w, "relative velocity of the secondary")],
                                _features(f, (k2, k3)), "d f / d(kappa2, kappa3)")})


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
    chi0, chi1 = sp.symbols("chi0 chi1", real=True)
    pre_p, pre_s = sp.symbols("pre_primary pre_secondary", real=True)
    chi_v = chi0 - chi1 * sp.Abs(pre_p - pre_s)
    post_p, post_s = model.impact_map(pre_p, pre_s, restitution=chi_v)
    return Effect("restitution_velocity", "a coefficient of restitution that falls with impact speed: "
                  "chi = chi0 - chi1 |approach velocity|", "impact_law",
                  ((chi0, "restitution at zero impact speed"), (chi1, "fall of restitution per unit impact speed")),
                  {"impact_map": ([(pre_p, "primary velocity before"), (pre_s, "secondary velocity before"),
                                   (model.rm, "mass ratio m/M"), (chi0, "chi0"), (chi1, "chi1")],
                                  [post_p, post_s], "(primary, secondary) velocity after")})


def contact_compliance():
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
                                          "the same for s > Tc (s - Tc/2)")})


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
