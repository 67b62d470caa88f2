# Generated from template templates/numba_module.py.j2 by `impactdamper derive`.
# Derivation hash: 7fd0ad0b14bbd4f2. Do not edit: change derivation/ and regenerate.
"""Candidate physics the paper's model leaves out (impactdamper diagnose).

Source: derivation/extensions.py.
All quantities are non-dimensional (time omega*t, displacement / x0, velocity / (x0*omega)).
"""
import math

import numba


@numba.njit(cache=True, fastmath=False)
def secondary_friction_features(u, up, w):
    """secondary_friction: d f / d(c_drag, mu_drag).

    Arguments, in order:
        u: displacement
        up: velocity
        w: relative velocity of the secondary
    Returns: d f / d(c_drag, mu_drag)
    """
    return (-w, -math.tanh(100.0*w))


@numba.njit(cache=True, fastmath=False)
def secondary_friction_secondary_acceleration(w, rm, c_drag, mu_drag):
    """secondary_friction: y2'' of the secondary: drag / rm.

    Arguments, in order:
        w: relative velocity
        rm: mass ratio m/M
        c_drag: viscous drag
        mu_drag: dry drag
    Returns: y2'' of the secondary: drag / rm
    """
    return -(c_drag*w + mu_drag*math.tanh(100.0*w))/rm


@numba.njit(cache=True, fastmath=False)
def contact_compliance_contact_ramp_during(s, Tc):
    """contact_compliance: displacement response to a unit velocity change, 0 <= s <= Tc.

    Arguments, in order:
        s: time since contact start
        Tc: contact duration
    Returns: displacement response to a unit velocity change, 0 <= s <= Tc
    """
    _t0 = math.pi*s
    return -(1.0/2.0)*(Tc*math.sin(_t0/Tc) - _t0)/math.pi


@numba.njit(cache=True, fastmath=False)
def contact_compliance_contact_ramp_after(s, Tc):
    """contact_compliance: the same for s > Tc (s - Tc/2).

    Arguments, in order:
        s: time since contact start
        Tc: contact duration
    Returns: the same for s > Tc (s - Tc/2)
    """
    return -(1.0/2.0)*Tc + s


@numba.njit(cache=True, fastmath=False)
def restitution_velocity_node_weight(speed, node_before, node, node_after):
    """restitution_velocity: weight of this node's value at this speed (the weights sum to 1).

    Arguments, in order:
        speed: impact speed (clamped to the end nodes)
        node_before: previous node
        node: this node
        node_after: next node
    Returns: weight of this node's value at this speed (the weights sum to 1)
    """
    _t0 = -speed
    return max(0.0, min(1.0, -(_t0 + node_after)/(node - node_after), -(_t0 + node_before)/(node - node_before)))


@numba.njit(cache=True, fastmath=False)
def restitution_velocity_impact_map(pre_primary, pre_secondary, rm, chi_speed):
    """restitution_velocity: (primary, secondary) velocity after.

    Arguments, in order:
        pre_primary: primary velocity before
        pre_secondary: secondary velocity before
        rm: mass ratio m/M
        chi_speed: restitution at this impact's speed
    Returns: (primary, secondary) velocity after
    """
    _t0 = 1.0/(rm + 1.0)
    _t1 = pre_secondary*rm
    _t2 = chi_speed*pre_primary
    _t3 = _t1 + pre_primary
    return (_t0*(_t1*chi_speed - _t2*rm + _t3), _t0*(_t2 + _t3 - chi_speed*pre_secondary))


@numba.njit(cache=True, fastmath=False)
def stick_slip_slip_velocity(up, v_belt):
    """stick_slip: slip velocity.

    Arguments, in order:
        up: velocity
        v_belt: belt speed
    Returns: slip velocity
    """
    return -up + v_belt


@numba.njit(cache=True, fastmath=False)
def stick_slip_release_margin(u, s_static):
    """stick_slip: > 0 while static friction holds a stuck mass.

    Arguments, in order:
        u: displacement
        s_static: static level
    Returns: > 0 while static friction holds a stuck mass
    """
    return s_static - u


@numba.njit(cache=True, fastmath=False)
def spring_nonlinearity_features(u, up, w, centre, half_range):
    """spring_nonlinearity: d f / d(k2 .. k8): T_2 .. T_8 of the scaled displacement.

    Arguments, in order:
        u: displacement
        up: velocity
        w: relative velocity of the secondary
        centre: centre of the scaled variable's range
        half_range: half its range: the recording's range maps to [-1, 1]
    Returns: d f / d(k2 .. k8): T_2 .. T_8 of the scaled displacement
    """
    _t0 = (1.0/((half_range)*(half_range)))
    _t1 = centre - u
    _t2 = ((_t1)*(_t1))
    _t3 = _t0*_t2
    _t4 = 4.0*_t3
    _t5 = -_t4
    _t6 = _t1/half_range
    _t7 = 8.0*_t3
    _t8 = _t0*((_t1)*(_t1))
    return (2.0*_t0*_t2 - 1.0, _t6*(_t5 + 3.0), -_t7*(1.0 - _t3) + 1.0, -_t6*(-_t4*(_t5 + 5.0) + 5.0), 2.0*_t0*_t2*(-_t7*(3.0 - 2.0*_t8) + 9.0) - 1.0, _t6*(-_t7*(-2.0*_t3*(7.0 - 4.0*_t8) + 7.0) + 7.0), -32.0*_t3*(-_t3*(-_t4*(2.0 - _t8) + 5.0) + 1.0) + 1.0)


@numba.njit(cache=True, fastmath=False)
def clearance_asymmetry_wall_gaps(x1, x2, d0, e):
    """clearance_asymmetry: (gap to right wall, gap to left wall).

    Arguments, in order:
        x1: primary displacement
        x2: secondary displacement
        d0: half clearance
        e: wall offset
    Returns: (gap to right wall, gap to left wall)
    """
    return (d0 + e + x1 - x2, d0 - e - x1 + x2)


@numba.njit(cache=True, fastmath=False)
def friction_higher_order_features(u, up, w, centre, half_range):
    """friction_higher_order: d f / d(c4 .. c10): T_4 .. T_10 of the scaled velocity.

    Arguments, in order:
        u: displacement
        up: velocity
        w: relative velocity of the secondary
        centre: centre of the scaled variable's range
        half_range: half its range: the recording's range maps to [-1, 1]
    Returns: d f / d(c4 .. c10): T_4 .. T_10 of the scaled velocity
    """
    _t0 = (1.0/((half_range)*(half_range)))
    _t1 = centre - up
    _t2 = ((_t1)*(_t1))
    _t3 = _t0*_t2
    _t4 = 8.0*_t3
    _t5 = 4.0*_t3
    _t6 = _t1/half_range
    _t7 = _t0*((_t1)*(_t1))
    _t8 = 2.0*_t7
    _t9 = -_t8
    _t10 = -4.0*_t7
    _t11 = 2.0*_t3
    return (-_t4*(1.0 - _t3) + 1.0, -_t6*(-_t5*(5.0 - _t5) + 5.0), 2.0*_t0*_t2*(-_t4*(_t9 + 3.0) + 9.0) - 1.0, _t6*(-_t4*(-_t11*(_t10 + 7.0) + 7.0) + 7.0), -32.0*_t3*(-_t3*(-_t5*(2.0 - _t7) + 5.0) + 1.0) + 1.0, -_t6*(-_t4*(-_t11*(-_t5*(_t10 + 9.0) + 27.0) + 15.0) + 9.0), 2.0*_t0*_t2*(-_t4*(-_t8*(8.0*_t7*(-_t9 - 5.0) + 35.0) + 25.0) + 25.0) - 1.0)


@numba.njit(cache=True, fastmath=False)
def track_friction_track_position(u, tau, v_belt):
    """track_friction: track position s (units x0).

    Arguments, in order:
        u: displacement
        tau: time
        v_belt: belt (drive) speed V / (x0 omega)
    Returns: track position s (units x0)
    """
    return tau*v_belt - u


@numba.njit(cache=True, fastmath=False)
def track_friction_features(u, tau, v_belt, s0):
    """track_friction: d f / d(delta0, delta1).

    Arguments, in order:
        u: displacement
        tau: time
        v_belt: belt (drive) speed V / (x0 omega)
        s0: track position of the expansion
    Returns: d f / d(delta0, delta1)
    """
    return (-1.0, s0 - tau*v_belt + u)


@numba.njit(cache=True, fastmath=False)
def track_friction_force(u, tau, v_belt, delta0, delta1, s0):
    """track_friction: f, the extra term on the left of u'' + u + h(u') + f = 0.

    Arguments, in order:
        u: displacement
        tau: time
        v_belt: belt (drive) speed V / (x0 omega)
        delta0: level
        delta1: gradient
        s0: track position of the expansion
    Returns: f, the extra term on the left of u'' + u + h(u') + f = 0
    """
    return -delta0 + delta1*(s0 - tau*v_belt + u)
