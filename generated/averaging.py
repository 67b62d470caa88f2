# Generated from template templates/numba_module.py.j2 by `impactdamper derive`.
# Derivation hash: 7c3143fcd5c1c846. Do not edit: change derivation/ and regenerate.
"""Averaged limit cycle of the uncontrolled oscillator (section 2.2).

Source: derivation/averaging.py.
All quantities are non-dimensional (time omega*t, displacement / x0, velocity / (x0*omega)).
"""
import math

import numba


@numba.njit(cache=True, fastmath=False)
def limit_cycle_amplitude(alpha, gamma):
    """Eq. (11): amplitude A1 of the uncontrolled limit cycle.

    Arguments, in order:
        alpha: linear friction coefficient of eq. (6) (negative: self-excited)
        gamma: cubic friction coefficient of eq. (6)
    Returns: A1
    """
    return ((2.0/3.0))*math.sqrt(3.0)*math.sqrt(-alpha/gamma)


@numba.njit(cache=True, fastmath=False)
def averaged_amplitude_rate(A, alpha, gamma):
    """Eq. (10): dA/dtau of the averaged amplitude equation.

    Arguments, in order:
        A: amplitude
        alpha: linear friction coefficient of eq. (6) (negative: self-excited)
        gamma: cubic friction coefficient of eq. (6)
    Returns: dA/dtau
    """
    return -(1.0/8.0)*A*(3.0*((A)*(A))*gamma + 4.0*alpha)


@numba.njit(cache=True, fastmath=False)
def averaged_mean_shift(A, beta):
    """First-order mean of u on a cycle of amplitude A (beta term).

    Arguments, in order:
        A: amplitude
        beta: quadratic friction coefficient of eq. (6)
    Returns: <u>
    """
    return ((1.0/2.0))*((A)*(A))*beta
