"""Section 5.2: the two-impacts-per-cycle periodic solution by piecewise equivalent linearization.

Time origin at an impact on the right-hand wall, the next impact (left wall) at tau1, the period
T = 2 pi / Omega. The 11 unknowns of the paper are c1, d1, c2, d2, rho1, rho2, v1, v2, Omega,
tau1, a; the 11 equations are (16)-(23), (25)-(27), written here as residuals (lhs - rhs).

Elimination to three equations in (a, Omega, tau1):
  * rho1, rho2 are explicit closed forms of (a, Omega, tau1) (linearization.py);
  * the left-wall impact (19), (21) is the impact map: x1'(tau1+), v2 from x1'(tau1-), v1;
  * displacement continuity (17) with that x1'(tau1+) gives c2, d2;
  * (16), (22), (23) are then linear in (c1, d1, v1) and solved by Cramer's rule;
  * what is left, the right-wall impact (18), (20) and the Fourier condition (27), is the
    3-equation residual. Its Jacobian is differentiated symbolically.
"""
from __future__ import annotations

import functools

import sympy as sp

from . import linearization as lin
from .model import alpha, beta, chi, d0, gamma, impact_map, rm
from .program import Program

a, Omega = lin.a, lin.Omega
tau1 = sp.Symbol("tau1", positive=True)
c1, d1, c2, d2 = sp.symbols("c1 d1 c2 d2", real=True)
rho1, rho2 = sp.symbols("rho1 rho2", real=True)
v1, v2 = sp.symbols("v1 v2", real=True)
UNKNOWNS = (c1, d1, c2, d2, rho1, rho2, v1, v2, Omega, tau1, a)
REDUCED_UNKNOWNS = (a, Omega, tau1)
PARAMS = (alpha, beta, gamma, d0, rm, chi)
period = 2 * sp.pi / Omega
_s = sp.Symbol("s", real=True)


def primary_motion(c, d, rho, time, wd=None):
    """Eq. (15): x1 = exp(-rho tau) (c cos(wd tau) + d sin(wd tau)), wd = sqrt(1 - rho^2)."""
    wd = sp.sqrt(1 - rho**2) if wd is None else wd
    return sp.exp(-rho * time) * (c * sp.cos(wd * time) + d * sp.sin(wd * time))


def primary_velocity(c, d, rho, time, wd=None):
    return sp.diff(primary_motion(c, d, rho, _s, wd), _s).subs(_s, time)


# complex numbers as (re, im) pairs of real expressions: keeps the printed code real and small
def _cmul(x, y):
    return (x[0] * y[0] - x[1] * y[1], x[0] * y[1] + x[1] * y[0])


def _cdiv(x, y):
    n = y[0] ** 2 + y[1] ** 2
    return ((x[0] * y[0] + x[1] * y[1]) / n, (x[1] * y[0] - x[0] * y[1]) / n)


def _cexp_diff(mu, hi, lo):
    """exp(mu hi) - exp(mu lo) for complex mu = (p, q)."""
    p, q = mu
    return (
        sp.exp(p * hi) * sp.cos(q * hi) - sp.exp(p * lo) * sp.cos(q * lo),
        sp.exp(p * hi) * sp.sin(q * hi) - sp.exp(p * lo) * sp.sin(q * lo),
    )


def fourier_piece(c, d, rho, wd, lo, hi):
    """(Re, Im) of int_lo^hi x1(tau) exp(i Omega tau) dtau for one piece of eq. (15), closed form.

    x1 = Re[C exp(lam tau)] with C = c - i d, lam = -rho + i wd, so
    x1 exp(i Omega tau) = C/2 exp(mu+ tau) + conj(C)/2 exp(mu- tau), mu+- = -rho + i (Omega +- wd).
    """
    re = im = 0
    for C, q in (((c / 2, -d / 2), Omega + wd), ((c / 2, d / 2), Omega - wd)):
        mu = (-rho, q)
        term = _cmul(C, _cdiv(_cexp_diff(mu, hi, lo), mu))
        re, im = re + term[0], im + term[1]
    return re, im


def _rho(lo, hi):
    return lin.equivalent_damping_expr().subs({lin.tau_a: lo, lin.tau_b: hi})


def _wall_equations(xa, va, xb, vb, T):
    """Eqs. (16)-(23) as residuals, given the two pieces of x1 and x1' as callables of tau."""
    return {
        16: xa(0) - xb(T),
        17: xb(tau1) - xa(tau1),
        # restitution, written without the division of (18)/(19)
        18: (va(0) - v1) + chi * (vb(T) - v2),
        19: (vb(tau1) - v2) + chi * (va(tau1) - v1),
        # momentum, divided by M
        20: va(0) + rm * v1 - (vb(T) + rm * v2),
        21: vb(tau1) + rm * v2 - (va(tau1) + rm * v1),
        22: xa(0) - xa(tau1) + 2 * d0 + v1 * tau1,
        23: xb(T) - xb(tau1) + 2 * d0 - v2 * (T - tau1),
    }


def _fourier_residual(re, im):
    """Eq. (27): a = (Omega/pi) |int_0^T x1 exp(i Omega tau) dtau|."""
    return a - Omega / sp.pi * sp.sqrt(re**2 + im**2)


@functools.lru_cache(maxsize=None)
def full_system():
    """The 11 residuals in the 11 unknowns, in the paper's numbering: {eq_no: expr}."""
    T = period
    eqs = _wall_equations(
        lambda tt: primary_motion(c1, d1, rho1, tt),
        lambda tt: primary_velocity(c1, d1, rho1, tt),
        lambda tt: primary_motion(c2, d2, rho2, tt),
        lambda tt: primary_velocity(c2, d2, rho2, tt),
        T,
    )
    w_1, w_2 = sp.sqrt(1 - rho1**2), sp.sqrt(1 - rho2**2)
    re1, im1 = fourier_piece(c1, d1, rho1, w_1, 0, tau1)
    re2, im2 = fourier_piece(c2, d2, rho2, w_2, tau1, T)
    eqs[25] = rho1 - _rho(0, tau1)
    eqs[26] = rho2 - _rho(tau1, T)
    eqs[27] = _fourier_residual(re1 + re2, im1 + im2)
    return dict(sorted(eqs.items()))


ELIMINATED = (16, 17, 19, 21, 22, 23, 25, 26)  # solved for; the rest are the reduced residuals
RESIDUAL_EQUATIONS = (18, 20, 27)


@functools.lru_cache(maxsize=None)
def reduced_program() -> Program:
    """The elimination as a straight-line program in (a, Omega, tau1) (see module docstring).

    Outputs: the residuals of eqs. (18), (20), (27). Every one of the 11 unknowns is a named step,
    so the generated kernel can also return them (recover_unknowns).
    """
    prog = Program(REDUCED_UNKNOWNS, PARAMS)
    T = prog.let("T", period)
    r1 = prog.let("rho1", _rho(0, tau1))  # (25)
    r2 = prog.let("rho2", _rho(tau1, T))  # (26)
    w1 = prog.let("w1", sp.sqrt(1 - r1**2))
    w2 = prog.let("w2", sp.sqrt(1 - r2**2))
    # primary state at tau1- as a linear function of (c1, d1): x = e1 (c1 cos + d1 sin) ...
    e1 = prog.let("e1", sp.exp(-r1 * tau1))
    cs1 = prog.let("cs1", sp.cos(w1 * tau1))
    sn1 = prog.let("sn1", sp.sin(w1 * tau1))
    # x1(tau1) = X_c c1 + X_d d1 ; x1'(tau1-) = Q_c c1 + Q_d d1
    Xc, Xd = prog.let("Xc", e1 * cs1), prog.let("Xd", e1 * sn1)
    Qc = prog.let("Qc", e1 * (-r1 * cs1 - w1 * sn1))
    Qd = prog.let("Qd", e1 * (-r1 * sn1 + w1 * cs1))
    # left-wall impact (19), (21) = impact map: p1 = i_pq q1 + i_pv v1, v2 = i_vq q1 + i_vv v1
    qq, vv = sp.symbols("qq vv", real=True)
    p1_map, v2_map = impact_map(qq, vv)
    ipq, ipv = (prog.let(n, sp.diff(p1_map, s_)) for n, s_ in (("ipq", qq), ("ipv", vv)))
    ivq, ivv = (prog.let(n, sp.diff(v2_map, s_)) for n, s_ in (("ivq", qq), ("ivv", vv)))
    # piece 2 propagated from tau1 over the flight time; (17) makes x1 continuous at tau1.
    # state at T- = [[P11, P12], [P21, P22]] @ [x1(tau1), x1'(tau1+)]
    h = prog.let("h2", T - tau1)
    e2 = prog.let("e2", sp.exp(-r2 * h))
    cs2 = prog.let("cs2", sp.cos(w2 * h))
    sn2 = prog.let("sn2", sp.sin(w2 * h))
    P11 = prog.let("P11", e2 * (cs2 + r2 / w2 * sn2))
    P12 = prog.let("P12", e2 * sn2 / w2)
    P21 = prog.let("P21", -e2 * sn2 / w2)
    P22 = prog.let("P22", e2 * (cs2 - r2 / w2 * sn2))
    # c1 = x1(0) and x1'(0+) = -rho1 c1 + w1 d1; express x1(T-), v2 linearly in (c1, d1, v1)
    unknowns = (c1, d1, v1)
    x_tau1 = Xc * c1 + Xd * d1
    q_tau1 = Qc * c1 + Qd * d1
    p_tau1 = ipq * q_tau1 + ipv * v1
    v2_lin = ivq * q_tau1 + ivv * v1
    xT_lin = P11 * x_tau1 + P12 * p_tau1
    eqs = [
        c1 - xT_lin,  # (16)
        c1 - x_tau1 + 2 * d0 + v1 * tau1,  # (22)
        xT_lin - x_tau1 + 2 * d0 - v2_lin * h,  # (23)
    ]
    A_mat, b_vec = sp.linear_eq_to_matrix([sp.expand(e) for e in eqs], list(unknowns))
    Asym = sp.Matrix(3, 3, lambda i, j: prog.let(f"A{i}{j}", A_mat[i, j]))
    bsym = [prog.let(f"b{i}", b_vec[i]) for i in range(3)]
    det = prog.let("det", Asym.det(method="berkowitz"))
    solved = {}
    for j, sym in enumerate(unknowns):  # Cramer's rule
        Aj = Asym.copy()
        Aj[:, j] = sp.Matrix(bsym)
        solved[sym] = prog.let(sym.name, Aj.det(method="berkowitz") / det)
    C1, D1, V1 = solved[c1], solved[d1], solved[v1]
    X1 = prog.let("x_tau1", x_tau1.subs({c1: C1, d1: D1}))
    Q1 = prog.let("q_tau1", q_tau1.subs({c1: C1, d1: D1}))
    P1 = prog.let("p_tau1", ipq * Q1 + ipv * V1)
    V2 = prog.let("v2", ivq * Q1 + ivv * V1)
    # c2, d2 of eq. (15b) (absolute time), from x1(tau1) = X1, x1'(tau1+) = P1
    E2 = prog.let("E2", sp.exp(r2 * tau1))
    ct, st = prog.let("ct2", sp.cos(w2 * tau1)), prog.let("st2", sp.sin(w2 * tau1))
    C2 = prog.let("c2", E2 * (X1 * ct - (P1 + r2 * X1) / w2 * st))
    D2 = prog.let("d2", E2 * (X1 * st + (P1 + r2 * X1) / w2 * ct))
    prog.let("x_T", P11 * X1 + P12 * P1)  # (16) holds by construction; kept for recovery and checks
    QT = prog.let("q_T", P21 * X1 + P22 * P1)
    P0 = prog.let("p_0", -r1 * C1 + w1 * D1)
    re1, im1 = fourier_piece(C1, D1, r1, w1, 0, tau1)
    re2, im2 = fourier_piece(C2, D2, r2, w2, tau1, T)
    re = prog.let("fourier_re", re1 + re2)
    im = prog.let("fourier_im", im1 + im2)
    prog.outputs = [
        (P0 - V1) + chi * (QT - V2),  # (18)
        P0 + rm * V1 - (QT + rm * V2),  # (20)
        _fourier_residual(re, im),  # (27)
    ]
    return prog


from .names import RECOVERED  # noqa: E402,F401  (defined without SymPy: the run time imports it)
