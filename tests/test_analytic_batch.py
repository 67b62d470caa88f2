"""The compiled continuation (runtime/analytic_batch.py) against analytic.solve, case by case."""
import numpy as np
import pytest

from impactdamper.derivation.periodic import RECOVERED
from impactdamper.runtime import analytic_batch as ab
from impactdamper.runtime.analytic import solve
from impactdamper.runtime.params import Params


def test_recovered_indices_match_the_derivation():
    names = ["C1", "D1", "C2", "D2", "RHO1", "RHO2", "V1", "V2", "X_TAU1", "Q_TAU1", "P_TAU1", "P_0", "Q_T", "X_T"]
    assert [getattr(ab, n) for n in names] == list(range(len(RECOVERED)))
    assert [n.lower() for n in names] == [n.lower() for n in RECOVERED]


@pytest.mark.parametrize("rm,chi", [(0.08, 0.8), (0.15, 0.6)])
def test_continuation_agrees_with_solve(rm, chi):
    d0s = np.round(np.arange(1.0, 2.0, 0.02), 6)
    sols = []
    g = None
    for d0 in d0s:
        s = solve(params=Params(d0=float(d0), rm=rm, chi=chi), guess=g)
        sols.append(s)
        if s.ok:
            g = (s.a, s.Omega, s.tau1)
    first = next(s for s in sols if s.ok)
    PAR = np.array([Params(d0=float(d), rm=rm, chi=chi).kernel_args for d in d0s])
    Y, ok = ab.solve_continuation(PAR, np.array([first.a, first.Omega, first.tau1]))
    assert ok.sum() >= 10
    for i, s in enumerate(sols):
        if ok[i]:
            assert s.ok, d0s[i]
            np.testing.assert_allclose(Y[i], [s.a, s.Omega, s.tau1], rtol=1e-9, atol=1e-9)


def test_validity_matches_check_solution():
    # converged roots, valid and not (d0 = 2.4, rm = 0.15: v1 > 0), judged by both
    from impactdamper.generated import periodic as gen_per
    from impactdamper.runtime.analytic import _root, check_solution, recover

    verdicts = []
    for d0, rm, guess in [(2.4, 0.15, None), (1.0, 0.08, None), (0.4, 0.15, None), (1.6, 0.08, (0.3, 0.5, 6.0)),
                          (1.6, 0.08, (1.0, 0.9, 3.0))]:
        p = Params(d0=d0, rm=rm, chi=0.8)
        y = np.array([solve(params=p).a, solve(params=p).Omega, solve(params=p).tau1]) if guess is None else \
            np.array(_root(guess, p)[0])
        un = np.empty(ab.N_RECOVERED)
        gen_per.recover_unknowns(*y, *p.kernel_args, un)
        expected = not check_solution(y, p, recover(y, p))
        assert ab.is_valid(y, un, d0) == expected
        verdicts.append(expected)
    assert True in verdicts and False in verdicts


def test_worst_gap_equals_direct_evaluation():
    c, d, rho, t0, span, x2, v = 0.7, -0.4, 0.03, 1.3, 2.9, 0.2, -0.35
    t = np.linspace(t0, t0 + span, 400)[1:-1]
    w = np.sqrt(1 - rho**2)
    x1 = np.exp(-rho * t) * (c * np.cos(w * t) + d * np.sin(w * t))
    direct = np.max(np.abs(x1 - (x2 + v * (t - t0))))
    assert ab._worst_gap(c, d, rho, t0, span, x2, v, 400) == pytest.approx(direct, rel=1e-12)
