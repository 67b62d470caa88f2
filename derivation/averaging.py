"""Section 2.2: Van der Pol transformation, averaging, the limit-cycle amplitude A1 (eqs. (7)-(11))."""
from __future__ import annotations

import functools

import sympy as sp

from .model import alpha, damping_force, gamma

A, psi = sp.symbols("A psi", positive=True)


@functools.lru_cache(maxsize=None)
def van_der_pol_system():
    """Eq. (9): A' and psi' for u = A sin psi, u' = A cos psi in u'' + u + h(u') = 0.

    Derived, not copied: differentiating u = A sin psi and imposing u' = A cos psi gives
    A' sin psi + A psi' cos psi = A cos psi; substituting into the equation of motion gives
    A' cos psi - A psi' sin psi = -A sin psi - h(A cos psi). Solved for A', psi'.
    """
    dA, dpsi = sp.symbols("dA dpsi")
    h = damping_force(A * sp.cos(psi))
    sol = sp.solve(
        [
            sp.Eq(dA * sp.sin(psi) + A * dpsi * sp.cos(psi), A * sp.cos(psi)),
            sp.Eq(dA * sp.cos(psi) - A * dpsi * sp.sin(psi), -A * sp.sin(psi) - h),
        ],
        [dA, dpsi],
        dict=True,
    )[0]
    return sp.simplify(sol[dA]), sp.simplify(sol[dpsi])


@functools.lru_cache(maxsize=None)
def averaged_amplitude_equation():
    """Eq. (10): the right-hand side of A' averaged over psi in [0, 2 pi]."""
    dA, _ = van_der_pol_system()
    return sp.factor(sp.integrate(sp.expand(dA), (psi, 0, 2 * sp.pi)) / (2 * sp.pi))


@functools.lru_cache(maxsize=None)
def limit_cycle_amplitude():
    """Eq. (11): the non-trivial equilibrium of the averaged equation (alpha < 0 < gamma)."""
    roots = sp.solve(sp.Eq(averaged_amplitude_equation(), 0), A)
    # keep the root that is positive in the paper's regime alpha < 0 < gamma
    (root,) = [r for r in roots if r != 0 and r.subs({alpha: -1, gamma: 1}) > 0]
    return sp.simplify(root)


@functools.lru_cache(maxsize=None)
def averaged_mean_shift():
    """Mean of u on the limit cycle to first order: u'' + u = -h(u') averaged gives
    <u> = -<h(A cos psi)> (only the even, beta term survives). Compared with Table 1's mean shift."""
    return sp.simplify(-sp.integrate(sp.expand(damping_force(A * sp.cos(psi))), (psi, 0, 2 * sp.pi)) / (2 * sp.pi))


# The paper's printed forms, transcribed, for the report.
PRINTED_EQ10 = -sp.Rational(1, 2) * A * (alpha + sp.Rational(3, 4) * gamma * A**2)
PRINTED_EQ11 = sp.sqrt(-4 * alpha / (3 * gamma))
