"""Every root of the analytic system, its validity and its branch (issue 15, item 1)."""
import json
import math

import pytest

from impactdamper.cli.main import main
from impactdamper.runtime.analytic import limit_cycle, solve, solve_all
from impactdamper.runtime.params import Params


def test_rejected_upper_root_at_small_clearance_is_listed_with_its_reason():
    # the independent computation: a = 2.1956, Omega = 0.9372, max |x2 - x1| = 0.490 > d0 = 0.4
    roots, chosen = solve_all(0.4, 0.15, 0.8)
    up = [r for r in roots if abs(r.a - 2.1956) < 1e-3]
    assert len(up) == 1
    r = up[0]
    assert r.Omega == pytest.approx(0.9372, abs=1e-4)
    assert r.branch == "upper" and not r.valid
    assert any("clearance" in p and "0.490" in p for p in r.problems), r.problems
    # the chosen root is what solve() returns, and it is on the lower branch
    assert chosen.branch == "lower" and chosen.a == pytest.approx(solve(0.4, 0.15, 0.8).a, rel=1e-9)


def test_paper_point_root_is_on_the_upper_branch():
    roots, chosen = solve_all(1.6, 0.08, 0.8)
    assert chosen.branch == "upper" and chosen.Omega == pytest.approx(0.9484, rel=0.002)  # paper's value
    assert any(r.branch == "lower" and r.valid for r in roots)  # the lower branch coexists


def test_upper_branch_tends_to_the_uncontrolled_limit_cycle_as_rm_vanishes():
    # physics: with a vanishing secondary mass the primary is the uncontrolled oscillator, a -> A1 (eq. 11)
    A1 = limit_cycle(Params(d0=1.6, rm=0.08, chi=0.8))["A1"]
    roots, chosen = solve_all(1.6, 0.004, 0.8)
    assert chosen.branch == "upper"
    assert chosen.a == pytest.approx(A1, rel=0.02) and chosen.Omega == pytest.approx(1.0, abs=0.01)


def test_cli_json_lists_every_root(capsys):
    assert main(["solve", "--d0", "0.4", "--rm", "0.15", "--chi", "0.8", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["a"] == pytest.approx(d["roots"][d["chosen_root"]]["a"])
    rejected = [r for r in d["roots"] if r["branch"] == "upper" and not r["valid"] and math.isclose(r["a"], 2.1956, abs_tol=1e-3)]
    assert rejected and rejected[0]["problems"]


def test_cli_text_says_which_root_and_why_others_were_rejected(capsys):
    assert main(["solve", "--d0", "0.4", "--rm", "0.15", "--chi", "0.8"]) == 0
    out = capsys.readouterr().out
    assert "lower branch" in out and "rejected: the secondary leaves the clearance" in out


def test_solve_all_survives_a_strongly_nonlinear_friction_law():
    """The friction identify fits on k168Nm_v4300 (beta, gamma hundreds of times the paper's) sends
    the root finder onto points where the compiled residual divides by zero: those starts fail, the
    call does not (it used to raise ZeroDivisionError out of `design`)."""
    from impactdamper.runtime.analytic import solve_all
    from impactdamper.runtime.params import Params

    for rm in (0.08, 0.15):
        for d0 in (0.004, 0.02, 0.05):
            roots, chosen = solve_all(params=Params(d0=d0, rm=rm, chi=0.7, alpha=-0.19144, beta=-14.958, gamma=112.18))
            assert all(r.converged or not r.valid for r in roots)
            assert chosen is None or chosen.valid
