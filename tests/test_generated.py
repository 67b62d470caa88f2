"""Generated kernels against SymPy's own evaluation, quadrature and finite differences."""
import math

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import quad

from impactdamper.derivation import emit, periodic
from impactdamper.generated import linearization as gen_lin
from impactdamper.generated import oscillator as gen_osc
from impactdamper.generated import periodic as gen_per

rng = np.random.default_rng(20070705)


def test_generated_tree_matches_derivation(tmp_path):
    """Regenerate everything into a temporary folder; it must equal the committed generated/."""
    emit.emit(tmp_path)
    for path in sorted(tmp_path.glob("*.py")):
        committed = emit.GENERATED_DIR / path.name
        assert committed.exists(), f"{path.name} is emitted but not committed"
        assert committed.read_text() == path.read_text(), f"generated/{path.name} is stale: run `impactdamper derive`"
    assert emit.check() == []


def test_generated_files_carry_header():
    for path in emit.GENERATED_DIR.glob("*.py"):
        head = path.read_text().splitlines()[:2]
        assert "Do not edit" in "".join(head) or "Do not edit" in head[0], path


@pytest.mark.parametrize("trial", range(20))
def test_rho_closed_form_equals_quadrature(trial):
    al, be, ga = -0.04 * rng.uniform(0.2, 3), rng.uniform(-0.05, 0.05), 0.0088 * rng.uniform(0.2, 3)
    a, Om = rng.uniform(0.1, 3.0), rng.uniform(0.7, 1.3)
    t0 = rng.uniform(0, 6)
    t1 = t0 + rng.uniform(0.3, 6)
    # written here independently: h(v) = alpha v - beta v^2 + gamma v^3 at v = d/dtau (a cos Omega tau)
    v = lambda t: -a * Om * math.sin(Om * t)  # noqa: E731
    num = quad(lambda t: (al * v(t) - be * v(t) ** 2 + ga * v(t) ** 3) * v(t), t0, t1, epsabs=1e-14, epsrel=1e-12)[0]
    den = 2 * quad(lambda t: v(t) ** 2, t0, t1, epsabs=1e-14, epsrel=1e-12)[0]
    assert gen_lin.equivalent_damping(a, Om, t0, t1, al, be, ga) == pytest.approx(num / den, rel=1e-9, abs=1e-13)


@pytest.fixture(scope="module")
def sympy_residual():
    prog = periodic.reduced_program()
    exprs = prog.substituted(prog.outputs)
    return sp.lambdify(list(periodic.REDUCED_UNKNOWNS) + list(periodic.PARAMS), exprs, "mpmath")


def _random_point():
    y = (rng.uniform(0.3, 2.4), rng.uniform(0.85, 1.05), rng.uniform(2.8, 3.8))
    par = (-0.04, -0.0099, 0.0088, rng.uniform(0.2, 2.4), rng.uniform(0.05, 0.2), rng.uniform(0.4, 1.0))
    return y, par


@pytest.mark.parametrize("trial", range(8))
def test_residual_equals_sympy_evaluation(trial, sympy_residual):
    y, par = _random_point()
    out = np.empty(3)
    gen_per.periodic_residual(*y, *par, out)
    ref = np.array([float(v) for v in sympy_residual(*y, *par)])
    np.testing.assert_allclose(out, ref, rtol=1e-9, atol=1e-11)


@pytest.mark.parametrize("trial", range(8))
def test_jacobian_equals_finite_differences(trial):
    y, par = _random_point()
    J = np.empty((3, 3))
    gen_per.periodic_jacobian(*y, *par, J)
    fd = np.empty((3, 3))
    for j in range(3):
        h = 1e-6 * max(1.0, abs(y[j]))
        yp, ym = list(y), list(y)
        yp[j] += h
        ym[j] -= h
        rp, rmn = np.empty(3), np.empty(3)
        gen_per.periodic_residual(*yp, *par, rp)
        gen_per.periodic_residual(*ym, *par, rmn)
        fd[:, j] = (rp - rmn) / (2 * h)
    np.testing.assert_allclose(J, fd, rtol=1e-5, atol=1e-7)


def test_oscillator_kernels_match_model():
    al, be, ga, rm, chi = -0.04, -0.0099, 0.0088, 0.1, 0.7
    x1, y1, x2, y2 = 0.3, -1.2, 0.5, 0.8
    rhs = gen_osc.free_flight_rhs(x1, y1, x2, y2, al, be, ga)
    assert rhs == pytest.approx((y1, -x1 - (al * y1 - be * y1**2 + ga * y1**3), y2, 0.0))
    p, s = gen_osc.impact_map(y1, y2, rm, chi)
    assert p + rm * s == pytest.approx(y1 + rm * y2)
    assert p - s == pytest.approx(-chi * (y1 - y2))
