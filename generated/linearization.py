# Generated from template templates/numba_module.py.j2 by `impactdamper derive`.
# Derivation hash: 7c3143fcd5c1c846. Do not edit: change derivation/ and regenerate.
"""Equivalent linear damping over part of a cycle (section 5.2).

Source: derivation/linearization.py.
All quantities are non-dimensional (time omega*t, displacement / x0, velocity / (x0*omega)).
"""
import math

import numba


@numba.njit(cache=True, fastmath=False)
def equivalent_damping(a, Omega, tau_a, tau_b, alpha, beta, gamma):
    """Eqs. (25)-(26) (velocity form): rho over [tau_a, tau_b] for x1* = a cos(Omega tau).

    Arguments, in order:
        a: Fourier amplitude
        Omega: frequency
        tau_a: interval start
        tau_b: interval end
        alpha: linear friction coefficient of eq. (6) (negative: self-excited)
        beta: quadratic friction coefficient of eq. (6)
        gamma: cubic friction coefficient of eq. (6)
    Returns: rho
    """
    _t0 = Omega*tau_a
    _t1 = Omega*tau_b
    _t2 = 2.0*_t0
    _t3 = math.sin(_t2)
    _t4 = 2.0*_t1
    _t5 = math.sin(_t4)
    _t6 = 6.0*alpha
    _t7 = math.cos(_t0)
    _t8 = 8.0*Omega*a*beta
    _t9 = math.cos(_t1)
    _t10 = ((3.0/4.0))*((Omega)*(Omega))*((a)*(a))*gamma
    return ((1.0/24.0))*(_t10*(12.0*_t0 - 8.0*_t3 + math.sin(4.0*_t0)) - _t10*(12.0*_t1 - 8.0*_t5 + math.sin(4.0*_t1)) + _t6*(_t2 - _t3) - _t6*(_t4 - _t5) + _t7*_t8*(((_t7)*(_t7)) - 3.0) - _t8*_t9*(((_t9)*(_t9)) - 3.0))/(_t0 - _t1 - (1.0/2.0)*_t3 + ((1.0/2.0))*_t5)
