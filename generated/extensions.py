# Generated from template templates/numba_module.py.j2 by `impactdamper derive`.
# Derivation hash: 7c3143fcd5c1c846. Do not edit: change derivation/ and regenerate.
"""Candidate physics the paper's model leaves out (impactdamper diagnose).

Source: derivation/extensions.py.
All quantities are non-dimensional (time omega*t, displacement / x0, velocity / (x0*omega)).
"""
import math

import numba

# the candidate effects, in the order diagnose tests them
EFFECT_IDS = ('secondary_friction',
 'contact_compliance',
 'restitution_velocity',
 'stick_slip',
 'spring_nonlinearity',
 'clearance_asymmetry',
 'friction_higher_order',
 'track_friction')
# each effect's residual group and what the paper's model leaves out
EFFECTS = {'secondary_friction': {'group': 'free_flight',
                        'physics': "drag on the loose mass's guide (viscous c w and dry mu sign(w), w = y2 - "
                                   'y1): the primary feels the reaction between impacts'},
 'contact_compliance': {'group': 'impact_shape',
                        'physics': 'compliant impacts of finite duration Tc instead of instantaneous ones'},
 'restitution_velocity': {'group': 'impact_law',
                          'physics': 'a coefficient of restitution that depends on impact speed: chi(s), a '
                                     'piecewise-linear curve through a few nodes at quantiles of the impact '
                                     'speeds'},
 'stick_slip': {'group': 'regime',
                'physics': "the mass reaches belt speed and sticks (slip velocity v_belt - u' = 0) until the "
                           'spring force exceeds static friction: the pure-slip assumption fails'},
 'spring_nonlinearity': {'group': 'free_flight',
                         'physics': 'a non-linear spring: restoring force u + f(u), f a smooth law of the '
                                    "displacement with f(0) = f'(0) = 0 (Chebyshev orders 2 and up on the "
                                    "recording's range)"},
 'clearance_asymmetry': {'group': 'walls',
                         'physics': 'walls not centred about the loose mass: the right wall at d0 + e, the '
                                    'left at d0 - e'},
 'friction_higher_order': {'group': 'free_flight',
                           'physics': 'friction beyond the cubic Taylor series of eq. (4): a smooth law of '
                                      "the velocity u' with nothing up to the cubic at u' = 0 (Chebyshev "
                                      "orders 4 and up on the recording's velocity range)"},
 'track_friction': {'group': 'free_flight',
                    'physics': 'a friction level that varies along the track: the slider at track position s '
                               '= V t - X feels an extra friction delta(s), a non-stationary offset (and, '
                               'through its gradient, stiffness)'}}
# Chebyshev orders of the spring's correction
SPRING_ORDERS = (2, 3, 4, 5, 6, 7, 8)
# Chebyshev orders of the friction's correction
FRICTION_ORDERS = (4, 5, 6, 7, 8, 9, 10)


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
def contact_compliance_contact_velocity_during(s, Tc):
    """contact_compliance: velocity response to a unit velocity change, 0 <= s <= Tc.

    Arguments, in order:
        s: time since contact start
        Tc: contact duration
    Returns: velocity response to a unit velocity change, 0 <= s <= Tc
    """
    return ((1.0/2.0))*(1.0 - math.cos(math.pi*s/Tc))


@numba.njit(cache=True, fastmath=False)
def contact_compliance_contact_velocity_mode(s, Tc, k):
    """contact_compliance: k-th correction to the velocity response, 0 <= s <= Tc.

    Arguments, in order:
        s: time since contact start
        Tc: contact duration
        k: mode number 1, 2, ...
    Returns: k-th correction to the velocity response, 0 <= s <= Tc
    """
    return math.sin(math.pi*k*s/Tc)


@numba.njit(cache=True, fastmath=False)
def contact_compliance_contact_wall_overshoot(v_approach, chi, Tc):
    """contact_compliance: (flight in, flight out): position beyond the wall at the pulse's centre.

    Arguments, in order:
        v_approach: approach speed, |primary - secondary| before
        chi: restitution
        Tc: contact duration
    Returns: (flight in, flight out): position beyond the wall at the pulse's centre
    """
    _t0 = ((1.0/2.0))*Tc*v_approach
    return (_t0, _t0*chi)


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
    """spring_nonlinearity: d f / d(k2 .. k8): T_2 .. T_8 of the scaled displacement less their tangents at u = 0.

    Arguments, in order:
        u: displacement
        up: velocity
        w: relative velocity of the secondary
        centre: centre of the scaled variable's range
        half_range: half its range: the recording's range maps to [-1, 1]
    Returns: d f / d(k2 .. k8): T_2 .. T_8 of the scaled displacement less their tangents at u = 0
    """
    _t0 = centre*u
    _t1 = ((centre)*(centre))
    _t2 = -_t1
    _t3 = centre - u
    _t4 = ((_t3)*(_t3))
    _t5 = (1.0/((half_range)*(half_range)))
    _t6 = 2.0*_t5
    _t7 = 1.0/half_range
    _t8 = ((centre)*(centre)*(centre))
    _t9 = 4.0*_t5
    _t10 = _t4*_t9
    _t11 = ((centre)*(centre)*(centre)*(centre))
    _t12 = _t11*_t5
    _t13 = ((_t3)*(_t3))*_t5
    _t14 = -_t13
    _t15 = 8.0*_t5
    _t16 = _t5*_t8
    _t17 = centre**5.0
    _t18 = (1.0/((half_range)*(half_range)*(half_range)*(half_range)))
    _t19 = _t1*_t5
    _t20 = 16.0*_t18
    _t21 = _t11*_t20
    _t22 = 4.0*_t13
    _t23 = -_t22
    _t24 = centre**6.0
    _t25 = _t15*_t4
    _t26 = half_range**(-6.0)
    _t27 = 64.0*_t26
    _t28 = _t11*_t18
    return (_t6*(2.0*_t0 + _t2 + _t4), _t7*(_t3*(3.0 - _t10) + _t8*_t9 - 3.0*centre - 3.0*u*(_t1*_t9 - 1.0)), _t15*(-_t12 - _t2 - _t4*(_t14 + 1.0) + 2.0*centre*u*(_t1*_t6 - 1.0)), _t7*(-20.0*_t16 + 16.0*_t17*_t18 - _t3*(-_t10*(_t23 + 5.0) + 5.0) + 5.0*centre - 5.0*u*(-12.0*_t19 + _t21 + 1.0)), _t6*(6.0*_t0*(-16.0*_t19 + _t21 + 3.0) - 9.0*_t1 + 24.0*_t12 - _t20*_t24 + _t4*(-_t25*(3.0 - 2.0*_t13) + 9.0)), _t7*(56.0*_t16 - 112.0*_t17*_t18 + _t27*centre**7.0 + _t3*(-_t25*(-_t4*_t6*(_t23 + 7.0) + 7.0) + 7.0) - 7.0*centre - 7.0*u*(24.0*_t19 + _t24*_t27 - 80.0*_t28 - 1.0)), 32.0*_t5*(-5.0*_t12 + 8.0*_t18*_t24 - _t2 - 4.0*_t26*centre**8.0 - _t4*(-_t13*(_t22*(-_t14 - 2.0) + 5.0) + 1.0) + 2.0*centre*u*(10.0*_t19 + 16.0*_t24*_t26 - 24.0*_t28 - 1.0)))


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
    """friction_higher_order: d f / d(c4 .. c10): T_4 .. T_10 of the scaled velocity less their cubics at u' = 0.

    Arguments, in order:
        u: displacement
        up: velocity
        w: relative velocity of the secondary
        centre: centre of the scaled variable's range
        half_range: half its range: the recording's range maps to [-1, 1]
    Returns: d f / d(c4 .. c10): T_4 .. T_10 of the scaled velocity less their cubics at u' = 0
    """
    _t0 = ((centre)*(centre))
    _t1 = -_t0
    _t3 = (1.0/((half_range)*(half_range)))
    _t2 = ((centre)*(centre)*(centre)*(centre))
    _t4 = _t2*_t3
    _t5 = ((up)*(up)*(up))
    _t6 = ((up)*(up))
    _t7 = _t0*_t3
    _t8 = centre - up
    _t9 = ((_t8)*(_t8))
    _t10 = _t3*((_t8)*(_t8))
    _t11 = -_t10
    _t12 = 8.0*_t3
    _t13 = 1.0/half_range
    _t14 = _t3*((centre)*(centre)*(centre))
    _t15 = centre**5.0
    _t16 = (1.0/((half_range)*(half_range)*(half_range)*(half_range)))
    _t17 = 8.0*_t7
    _t18 = _t3*_t5
    _t19 = 16.0*_t16
    _t20 = _t19*_t2
    _t21 = 4.0*_t10
    _t22 = -_t21
    _t23 = centre**6.0
    _t24 = 10.0*_t7
    _t25 = 32.0*_t3
    _t26 = _t5*centre
    _t27 = centre*up
    _t28 = _t16*_t2
    _t29 = 80.0*_t28
    _t30 = 2.0*_t10
    _t31 = -_t30
    _t32 = _t12*_t9
    _t33 = 2.0*_t3
    _t34 = centre**7.0
    _t35 = half_range**(-6.0)
    _t36 = 64.0*_t35
    _t37 = -20.0*_t7
    _t38 = 24.0*_t28
    _t39 = centre**8.0
    _t40 = _t35*_t39
    _t41 = -40.0*_t7
    _t42 = _t23*_t35
    _t43 = half_range**(-8.0)
    _t44 = 256.0*_t43
    _t45 = _t39*_t44
    return (_t12*(-_t1 + 4.0*_t3*_t5*centre - _t4 - _t6*(6.0*_t7 - 1.0) - _t9*(_t11 + 1.0) + 2.0*centre*up*(2.0*_t7 - 1.0)), _t13*(-20.0*_t14 + 16.0*_t15*_t16 - 20.0*_t18*(_t17 - 1.0) + 20.0*_t3*_t6*centre*(_t17 - 3.0) - _t8*(-4.0*_t3*_t9*(_t22 + 5.0) + 5.0) + 5.0*centre - 5.0*up*(_t20 - 12.0*_t7 + 1.0)), _t33*(-9.0*_t0 - _t19*_t23 + _t25*_t26*(_t24 - 3.0) + 6.0*_t27*(_t20 - 16.0*_t7 + 3.0) + 24.0*_t4 - 3.0*_t6*(_t29 - 48.0*_t7 + 3.0) + _t9*(-_t32*(_t31 + 3.0) + 9.0)), _t13*(56.0*_t14 - 112.0*_t15*_t16 - 56.0*_t18*(40.0*_t28 + _t37 + 1.0) + 56.0*_t3*_t6*centre*(_t37 + _t38 + 3.0) + _t34*_t36 + _t8*(-_t32*(-_t33*_t9*(_t22 + 7.0) + 7.0) + 7.0) - 7.0*centre - 7.0*up*(_t23*_t36 - _t29 + 24.0*_t7 - 1.0)), _t25*(-_t1 + 8.0*_t16*_t23 + 4.0*_t3*_t5*centre*(56.0*_t28 + _t41 + 5.0) - 5.0*_t4 - 4.0*_t40 - _t6*(-120.0*_t28 + 112.0*_t42 + 30.0*_t7 - 1.0) - _t9*(-_t10*(_t21*(-_t11 - 2.0) + 5.0) + 1.0) + 2.0*centre*up*(_t24 - _t38 + 16.0*_t42 - 1.0)), _t13*(-120.0*_t14 + 432.0*_t15*_t16 - 24.0*_t18*(-840.0*_t28 + 896.0*_t42 + 180.0*_t7 - 5.0) + 72.0*_t3*_t6*centre*(-168.0*_t28 + 128.0*_t42 + 60.0*_t7 - 5.0) - 576.0*_t34*_t35 + 256.0*_t43*centre**9.0 - _t8*(-_t32*(-_t30*(_t21*(-_t22 - 9.0) + 27.0) + 15.0) + 9.0) + 9.0*centre - 9.0*up*(240.0*_t28 + _t41 - 448.0*_t42 + _t45 + 1.0)), _t33*(-25.0*_t0 - 560.0*_t16*_t23 + 160.0*_t26*_t3*(-224.0*_t28 + 192.0*_t42 + 70.0*_t7 - 5.0) + 10.0*_t27*(336.0*_t28 - 512.0*_t42 + _t45 - 80.0*_t7 + 5.0) + 200.0*_t4 + 640.0*_t40 - _t44*centre**10.0 - 5.0*_t6*(1680.0*_t28 + 2304.0*_t39*_t43 - 3584.0*_t42 - 240.0*_t7 + 5.0) + _t9*(-_t32*(-_t30*(8.0*_t10*(-_t31 - 5.0) + 35.0) + 25.0) + 25.0)))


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
