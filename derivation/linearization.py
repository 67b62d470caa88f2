"""Equivalent linearization of the friction force over a sub-interval of a cycle (eqs. (24)-(26)).

On [tau_a, tau_b] the non-linear force h(x1') is replaced by 2 rho x1'. Minimising the mean
square of h(v*) - 2 rho v* over the interval, with the one-term Fourier approximation
x1* = a cos(Omega tau) of eq. (24) and v* = x1*' = -a Omega sin(Omega tau), gives

    rho = int h(v*) v* dtau / (2 int v*^2 dtau).

The printed eqs. (25)-(26) write x1* where the velocity x1*' belongs (h depends on velocity):
PRINTED_RHO below is the printed form, kept only so the report can show the two differ.
"""
from __future__ import annotations

import functools

import sympy as sp

from .model import alpha, beta, damping_force, gamma

a, Omega = sp.symbols("a Omega", positive=True)
tau_a, tau_b, s = sp.symbols("tau_a tau_b s", real=True)


def fourier_displacement(time):
    """Eq. (24): x1*(tau) = a cos(Omega tau)."""
    return a * sp.cos(Omega * time)


def fourier_velocity(time):
    return sp.diff(fourier_displacement(s), s).subs(s, time)


def _interval_integral(integrand):
    """int_{tau_a}^{tau_b} of a polynomial in sin/cos(Omega s), in closed form, no Piecewise."""
    val = sp.integrate(sp.expand(integrand), (s, tau_a, tau_b))
    return sp.simplify(sp.piecewise_fold(val).args[0][0] if isinstance(val, sp.Piecewise) else val)


@functools.lru_cache(maxsize=None)
def equivalent_damping():
    """rho(a, Omega, tau_a, tau_b; alpha, beta, gamma) in closed form, as (numerator, denominator)
    of rho = numerator / denominator."""
    v = fourier_velocity(s)
    num = _interval_integral(damping_force(v) * v)
    den = 2 * _interval_integral(v**2)
    return num, den


@functools.lru_cache(maxsize=None)
def equivalent_damping_expr():
    num, den = equivalent_damping()
    return num / den


# Eq. (25)/(26) exactly as printed: displacement x1* in place of the velocity.
def printed_rho():
    x = fourier_displacement(s)
    num = _interval_integral(alpha * x**2 - beta * x**3 + gamma * x**4)
    den = 2 * _interval_integral(x**2)
    return num / den


def full_cycle_damping():
    """rho over a whole period, alpha/2 + 3/8 gamma (a Omega)^2: zero exactly on the averaged
    limit cycle a Omega = A1, a consistency check between sections 2 and 5."""
    return sp.simplify(equivalent_damping_expr().subs({tau_a: 0, tau_b: 2 * sp.pi / Omega}))
