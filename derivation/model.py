"""The oscillator of Zinjade & Mallik (2007), written once.

Everything numeric in the project is generated from, or checked against, the expressions here.

Units: the dimensional model (eq. (1)) is in SI; everything after `nondimensional_eom` is
non-dimensional: time tau = omega t with omega = sqrt(k/M), displacement in units of the
static offset x0 = F(V0)/k, velocity in units of x0*omega.
"""
from __future__ import annotations

import functools

import sympy as sp

# --- dimensional symbols (SI) -------------------------------------------------------------
t = sp.Symbol("t", real=True)
M, k = sp.symbols("M k", positive=True)  # primary mass (kg), spring stiffness (N/m)
V0 = sp.Symbol("V0", positive=True)  # belt speed (m/s)
# F(V0) and the derivatives of friction with respect to slip velocity at V0
F0 = sp.Symbol("F0", positive=True)
F1, F2, F3 = sp.symbols("F1 F2 F3", real=True)

# --- non-dimensional symbols --------------------------------------------------------------
tau = sp.Symbol("tau", real=True)
alpha, beta, gamma = sp.symbols("alpha beta gamma", real=True)
d0 = sp.Symbol("d0", positive=True)  # half clearance / x0 (paper: d0 = d / (2 x0))
rm = sp.Symbol("rm", nonnegative=True)  # mass ratio m / M
chi = sp.Symbol("chi", positive=True)  # coefficient of restitution

# The paper's definitions of alpha, beta, gamma (section 2.1, below eq. (6)).
PAPER_COEFFICIENTS = {
    alpha: F1 / sp.sqrt(M * k),
    beta: F2 * F0 / (2 * M * k),
    gamma: F3 * F0**2 / (6 * (M * k) ** sp.Rational(3, 2)),
}


def friction_taylor(slip, order: int = 3):
    """F(V0 - xdot) expanded about V0 to `order`, in the symbols F0..F3 (eq. (4))."""
    xdot = V0 - slip
    derivs = [F0, F1, F2, F3]
    return sum(derivs[n] * (-xdot) ** n / sp.factorial(n) for n in range(order + 1))


@functools.lru_cache(maxsize=None)
def dimensional_eom():
    """Eq. (3)/(5): M x'' + k x - (F(V0 - x') - F(V0)) = 0, x = X - F(V0)/k, as an expression."""
    x = sp.Function("x")(t)
    friction = friction_taylor(V0 - x.diff(t))
    return M * x.diff(t, 2) + k * x - (friction - F0), x


@functools.lru_cache(maxsize=None)
def nondimensional_eom():
    """Eq. (6) derived from eq. (5): substitute x = x0 u(tau), tau = omega t, divide by k x0.

    Returns (expr, (u, up, upp)) where expr = u'' + u + h(u'), with plain symbols u, up, upp for
    u, u', u''. The coefficients of up, up**2, up**3 are identified with alpha, -beta, gamma
    and checked against the paper's definitions.
    """
    eom, x = dimensional_eom()
    omega = sp.sqrt(k / M)
    x0 = F0 / k
    u, up, upp = sp.symbols("u up upp", real=True)
    # x(t) = x0 u(omega t): x' = x0 omega u', x'' = x0 omega^2 u''
    expr = eom.subs({x.diff(t, 2): x0 * omega**2 * upp, x.diff(t): x0 * omega * up}).subs(x, x0 * u)
    expr = sp.expand(sp.simplify(expr / (k * x0)))
    poly = sp.Poly(expr, upp, u, up)
    coeff = {m: sp.simplify(c) for m, c in zip(poly.monoms(), poly.coeffs())}
    # structure check: u'' + u + c1 u' + c2 u'^2 + c3 u'^3 and nothing else
    assert set(coeff) == {(1, 0, 0), (0, 1, 0), (0, 0, 1), (0, 0, 2), (0, 0, 3)}, coeff
    assert coeff[(1, 0, 0)] == 1 and coeff[(0, 1, 0)] == 1
    derived = {alpha: coeff[(0, 0, 1)], beta: -coeff[(0, 0, 2)], gamma: coeff[(0, 0, 3)]}
    for sym, value in derived.items():
        assert sp.simplify(value - PAPER_COEFFICIENTS[sym]) == 0, (sym, value)
    return upp + u + damping_force(up), (u, up, upp)


def damping_force(v, a=alpha, b=beta, c=gamma):
    """The non-linear friction 'damping' force of eq. (6), a function of VELOCITY v = u'.

    The printed eq. (6) and (13a) write u^2, u^3 (x1^2, x1^3) where the friction's dependence on
    slip velocity requires u'^2, u'^3 (as eq. (5) and (13b) have it); nondimensional_eom() derives
    this form from eq. (5).
    """
    return a * v - b * v**2 + c * v**3


# --- two-mass system with impact damper (section 5.1, eq. (13)) -----------------------------
# State: (x1, y1, x2, y2) = primary displacement and velocity, secondary displacement and
# velocity, non-dimensional, x measured from the shifted equilibrium (x1 = (X1 - x0)/x0).
x1, y1, x2, y2 = sp.symbols("x1 y1 x2 y2", real=True)
STATE = (x1, y1, x2, y2)
PARAMS = (alpha, beta, gamma, d0, rm, chi)


def free_flight_rhs():
    """Eq. (13): primary driven by belt friction, secondary force-free (between impacts)."""
    return (y1, -x1 - damping_force(y1), y2, sp.Integer(0))


def carried_rhs():
    """Secondary pressed against a wall (chatter has ended): the two move as one mass (1+rm)."""
    acc = (-x1 - damping_force(y1)) / (1 + rm)
    return (y1, acc, y1, acc)


def carried_contact_force():
    """Force the wall exerts on a carried secondary (units of k x0): rm * common acceleration.

    On the right wall (x2 = x1 + d0) the wall can only push the secondary to the left (force <= 0),
    on the left wall only to the right (force >= 0); the secondary leaves when the sign would flip.
    """
    return rm * carried_rhs()[1]


def wall_gaps():
    """Impact conditions |x1 - x2| = d0, one gap per wall, positive while the secondary is free."""
    right = d0 - (x2 - x1)  # secondary meets the right wall (x2 = x1 + d0)
    left = d0 - (x1 - x2)  # secondary meets the left wall (x2 = x1 - d0)
    return right, left


def impact_map(pre_primary, pre_secondary, mass_ratio=rm, restitution=chi):
    """Velocities just after an impact: momentum conserved (eqs. (20)-(21)), relative velocity
    reversed and scaled by chi (eqs. (18)-(19)). Non-dimensional, masses in units of M."""
    post_p, post_s = sp.symbols("post_p post_s")
    sol = sp.solve(
        [
            sp.Eq(post_p + mass_ratio * post_s, pre_primary + mass_ratio * pre_secondary),
            sp.Eq(post_p - post_s, -restitution * (pre_primary - pre_secondary)),
        ],
        [post_p, post_s],
        dict=True,
    )[0]
    return sp.simplify(sol[post_p]), sp.simplify(sol[post_s])
