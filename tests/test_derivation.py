"""Symbolic checks of the derivation against the paper's printed equations (section 2)."""
import sympy as sp

from impactdamper.derivation import averaging, linearization, model


def test_nondimensional_eom_has_velocity_friction():
    eom, (u, up, upp) = model.nondimensional_eom()
    al, be, ga = model.alpha, model.beta, model.gamma
    assert sp.expand(eom - (upp + u + al * up - be * up**2 + ga * up**3)) == 0
    # the printed eq. (6) (u^2, u^3) is not what eq. (5) gives
    assert sp.expand(eom - (upp + u + al * up - be * u**2 + ga * u**3)) != 0


def test_averaged_equation_is_eq10():
    A = averaging.A
    al, ga = model.alpha, model.gamma
    printed = -sp.Rational(1, 2) * A * (al + sp.Rational(3, 4) * ga * A**2)
    assert sp.simplify(averaging.averaged_amplitude_equation() - printed) == 0


def test_limit_cycle_amplitude_is_eq11():
    al, ga = model.alpha, model.gamma
    A1 = averaging.limit_cycle_amplitude()
    assert sp.simplify(A1**2 - (-4 * al / (3 * ga))) == 0
    # paper: A1 = 24.671 mm, peak-to-peak 49.342 mm for x0 = 10 mm. With the rounded eq. (12)
    # values sqrt(0.16/0.0264) = 2.46183 exactly, i.e. 49.237 mm (0.21 % below the print).
    ptp_mm = 2 * float(A1.subs({al: -0.04, ga: 0.0088})) * 10.0
    assert abs(ptp_mm - 49.342) / 49.342 < 0.005
    assert abs(ptp_mm - 2 * (0.16 / 0.0264) ** 0.5 * 10) < 1e-9


def test_full_cycle_equivalent_damping_vanishes_on_limit_cycle():
    # sections 2 and 5 must agree: over a whole period rho = alpha/2 + 3/8 gamma (a Omega)^2
    full = linearization.full_cycle_damping()
    al, ga = model.alpha, model.gamma
    a, Om = linearization.a, linearization.Omega
    assert sp.simplify(full - (al / 2 + sp.Rational(3, 8) * ga * (a * Om) ** 2)) == 0


def test_impact_map_conserves_momentum_and_reverses_relative_velocity():
    q, w = sp.symbols("q w", real=True)
    p, s = model.impact_map(q, w)
    assert sp.simplify(p + model.rm * s - (q + model.rm * w)) == 0
    assert sp.simplify((p - s) + model.chi * (q - w)) == 0


def test_saltation_is_the_same_for_both_walls():
    # the gap normal enters numerator and denominator: one kernel serves both walls
    import sympy as sp

    from impactdamper.derivation import saltation

    diff = saltation.impact_saltation("right") - saltation.impact_saltation("left")
    assert sp.simplify(diff) == sp.zeros(4, 4)
