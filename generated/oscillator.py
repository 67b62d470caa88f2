# Generated from template templates/numba_module.py.j2 by `impactdamper derive`.
# Derivation hash: 7c3143fcd5c1c846. Do not edit: change derivation/ and regenerate.
"""Equations of motion and impact law for the simulator (section 5.1).

Source: derivation/model.py, derivation/saltation.py.
All quantities are non-dimensional (time omega*t, displacement / x0, velocity / (x0*omega)).
"""
import math

import numba


@numba.njit(cache=True, fastmath=False)
def free_flight_rhs(x1, y1, x2, y2, alpha, beta, gamma):
    """Eq. (13), corrected: d/dtau of the state between impacts.

    Arguments, in order:
        x1: primary displacement
        y1: primary velocity
        x2: secondary displacement
        y2: secondary velocity
        alpha: linear friction coefficient of eq. (6) (negative: self-excited)
        beta: quadratic friction coefficient of eq. (6)
        gamma: cubic friction coefficient of eq. (6)
    Returns: (x1', y1', x2', y2')
    """
    return (y1, -alpha*y1 + beta*((y1)*(y1)) - gamma*((y1)*(y1)*(y1)) - x1, y2, 0.0)


@numba.njit(cache=True, fastmath=False)
def free_flight_jacobian(x1, y1, x2, y2, alpha, beta, gamma, out):
    """d(free_flight_rhs)/d(state), row-major 4x4.

    Arguments, in order:
        x1: primary displacement
        y1: primary velocity
        x2: secondary displacement
        y2: secondary velocity
        alpha: linear friction coefficient of eq. (6) (negative: self-excited)
        beta: quadratic friction coefficient of eq. (6)
        gamma: cubic friction coefficient of eq. (6)
        out: output array, shape (4, 4)
    """
    out[0, 0] = 0.0
    out[0, 1] = 1.0
    out[0, 2] = 0.0
    out[0, 3] = 0.0
    out[1, 0] = -1.0
    out[1, 1] = -alpha + 2.0*beta*y1 - 3.0*gamma*((y1)*(y1))
    out[1, 2] = 0.0
    out[1, 3] = 0.0
    out[2, 0] = 0.0
    out[2, 1] = 0.0
    out[2, 2] = 0.0
    out[2, 3] = 1.0
    out[3, 0] = 0.0
    out[3, 1] = 0.0
    out[3, 2] = 0.0
    out[3, 3] = 0.0


@numba.njit(cache=True, fastmath=False)
def carried_rhs(x1, y1, x2, y2, alpha, beta, gamma, rm):
    """Secondary carried by a wall (after chatter): one mass 1 + rm.

    Arguments, in order:
        x1: primary displacement
        y1: primary velocity
        x2: secondary displacement
        y2: secondary velocity
        alpha: linear friction coefficient of eq. (6) (negative: self-excited)
        beta: quadratic friction coefficient of eq. (6)
        gamma: cubic friction coefficient of eq. (6)
        rm: mass ratio m/M
    Returns: (x1', y1', x2', y2')
    """
    _t0 = -(alpha*y1 - beta*((y1)*(y1)) + gamma*((y1)*(y1)*(y1)) + x1)/(rm + 1.0)
    return (y1, _t0, y1, _t0)


@numba.njit(cache=True, fastmath=False)
def carried_contact_force(x1, y1, x2, y2, alpha, beta, gamma, rm):
    """Wall force on a carried secondary, units of k x0.

    Arguments, in order:
        x1: primary displacement
        y1: primary velocity
        x2: secondary displacement
        y2: secondary velocity
        alpha: linear friction coefficient of eq. (6) (negative: self-excited)
        beta: quadratic friction coefficient of eq. (6)
        gamma: cubic friction coefficient of eq. (6)
        rm: mass ratio m/M
    Returns: force
    """
    return -rm*(alpha*y1 - beta*((y1)*(y1)) + gamma*((y1)*(y1)*(y1)) + x1)/(rm + 1.0)


@numba.njit(cache=True, fastmath=False)
def impact_map(pre_primary, pre_secondary, rm, chi):
    """Velocities after an impact: momentum kept, relative velocity * -chi.

    Arguments, in order:
        pre_primary: primary velocity before
        pre_secondary: secondary velocity before
        rm: mass ratio m/M
        chi: coefficient of restitution
    Returns: (primary velocity after, secondary velocity after)
    """
    _t0 = 1.0/(rm + 1.0)
    _t1 = pre_secondary*rm
    _t2 = chi*pre_primary
    _t3 = _t1 + pre_primary
    return (_t0*(_t1*chi - _t2*rm + _t3), _t0*(_t2 + _t3 - chi*pre_secondary))


@numba.njit(cache=True, fastmath=False)
def wall_gaps(x1, x2, d0):
    """Distances to the right and left wall: an impact when one reaches 0.

    Arguments, in order:
        x1: primary displacement
        x2: secondary displacement
        d0: half clearance d/(2 x0)
    Returns: (gap to right wall, gap to left wall)
    """
    return (d0 + x1 - x2, d0 - x1 + x2)


@numba.njit(cache=True, fastmath=False)
def impact_saltation(x1, y1, x2, y2, alpha, beta, gamma, rm, chi, out):
    """Saltation matrix of an impact (either wall: the gap normal cancels), pre-impact state, 4x4.

    Arguments, in order:
        x1: primary displacement
        y1: primary velocity
        x2: secondary displacement
        y2: secondary velocity
        alpha: linear friction coefficient of eq. (6) (negative: self-excited)
        beta: quadratic friction coefficient of eq. (6)
        gamma: cubic friction coefficient of eq. (6)
        rm: mass ratio m/M
        chi: coefficient of restitution
        out: output array, shape (4, 4)
    """
    _t0 = 1.0/(y1 - y2)
    _t1 = rm + 1.0
    _t2 = 1.0/_t1
    _t3 = rm*y2
    _t4 = chi*rm
    _t5 = _t3 + y1
    _t6 = _t3*chi - _t4*y1 + _t5
    _t7 = _t2*_t6
    _t8 = _t0*(-_t7 + y1)
    _t9 = alpha*y1 - beta*((y1)*(y1)) + gamma*((y1)*(y1)*(y1)) + x1
    _t10 = _t2*(_t4 - 1.0)
    _t11 = _t0*(_t10*_t9 + _t7*alpha + x1 - ((_t6)*(_t6))*beta/((_t1)*(_t1)) + ((_t6)*(_t6)*(_t6))*gamma/((_t1)*(_t1)*(_t1)))
    _t12 = _t2*(chi + 1.0)
    _t13 = _t0*(-_t2*(_t5 + chi*y1 - chi*y2) + y2)
    _t14 = _t0*_t12*_t9
    out[0, 0] = 1.0 - _t8
    out[0, 1] = 0.0
    out[0, 2] = _t8
    out[0, 3] = 0.0
    out[1, 0] = -_t11
    out[1, 1] = -_t10
    out[1, 2] = _t11
    out[1, 3] = _t12*rm
    out[2, 0] = -_t13
    out[2, 1] = 0.0
    out[2, 2] = _t13 + 1.0
    out[2, 3] = 0.0
    out[3, 0] = _t14
    out[3, 1] = _t12
    out[3, 2] = -_t14
    out[3, 3] = -_t2*(chi - rm)


@numba.njit(cache=True, fastmath=False)
def section_projection(x1, y1, x2, y2, alpha, beta, gamma, out):
    """Projection of a post-impact perturbation onto the right-wall section along the flow, 4x4.

    Arguments, in order:
        x1: primary displacement
        y1: primary velocity
        x2: secondary displacement
        y2: secondary velocity
        alpha: linear friction coefficient of eq. (6) (negative: self-excited)
        beta: quadratic friction coefficient of eq. (6)
        gamma: cubic friction coefficient of eq. (6)
        out: output array, shape (4, 4)
    """
    _t0 = 1.0/(y1 - y2)
    _t1 = _t0*y1
    _t2 = _t0*(alpha*y1 - beta*((y1)*(y1)) + gamma*((y1)*(y1)*(y1)) + x1)
    _t3 = _t0*y2
    out[0, 0] = 1.0 - _t1
    out[0, 1] = 0.0
    out[0, 2] = _t1
    out[0, 3] = 0.0
    out[1, 0] = _t2
    out[1, 1] = 1.0
    out[1, 2] = -_t2
    out[1, 3] = 0.0
    out[2, 0] = -_t3
    out[2, 1] = 0.0
    out[2, 2] = _t3 + 1.0
    out[2, 3] = 0.0
    out[3, 0] = 0.0
    out[3, 1] = 0.0
    out[3, 2] = 0.0
    out[3, 3] = 1.0
