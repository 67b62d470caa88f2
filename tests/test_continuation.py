"""Pseudo-arclength continuation: folds, period doubling, Neimark-Sacker, checked by direct solves."""
import json

import numpy as np
import pytest

from impactdamper.cli.main import main
from impactdamper.runtime.analytic import solve, solve_all
from impactdamper.runtime.continuation import continue_analytic, continue_orbit_palc
from impactdamper.runtime.orbit import find_orbit
from impactdamper.runtime.params import Params

P = Params(d0=2.0, rm=0.08, chi=0.8)


def _leg_points_at(branch, p_target):
    """Interpolated x where the branch crosses p = p_target, one per crossing, in branch order."""
    pts = branch.points
    out = []
    for a, b in zip(pts, pts[1:]):
        if (a.p - p_target) * (b.p - p_target) <= 0 and a.p != b.p:
            w = (p_target - a.p) / (b.p - a.p)
            out.append((1 - w) * a.x + w * b.x)
    return out


@pytest.fixture(scope="module")
def analytic_branch():
    return continue_analytic(P, "d0", 2.4)


def test_analytic_fold_is_where_two_direct_roots_meet(analytic_branch):
    folds = [s for s in analytic_branch.special if s.kind == "fold"]
    assert len(folds) == 1
    d_fold = folds[0].p
    # both sides of the fold match cold-start roots of the direct solver at d0 = 2.2
    roots = [r for r in solve_all(params=P.with_(d0=2.2))[0] if r.valid]
    legs = _leg_points_at(analytic_branch, 2.2)
    assert len(legs) == 2
    for x in legs:
        sol = solve(params=P.with_(d0=2.2), guess=x)
        assert sol.ok
        assert min(abs(sol.a - r.a) for r in roots) < 1e-8
    assert abs(legs[0][0] - legs[1][0]) > 0.2  # the upper and the lower root, not one twice
    # independently of the bisection: below the fold two roots whose squared distance grows
    # linearly with the distance to the fold (normal form of a fold); above it none nearby
    x_f = np.array(folds[0].x)
    seps = []
    for dd in (1e-4, 4e-4):
        p = P.with_(d0=d_fold - dd)
        a = solve(params=p, guess=x_f + [0.02, 0, 0]).a
        b = solve(params=p, guess=x_f - [0.02, 0, 0]).a
        seps.append(abs(a - b))
    assert seps[1] ** 2 / seps[0] ** 2 == pytest.approx(4, rel=0.05)
    above = solve(params=P.with_(d0=d_fold + 1e-4), guess=x_f)
    assert not above.ok or abs(above.a - x_f[0]) > 0.05


@pytest.fixture(scope="module")
def leg3():
    # start on the stable part of the RL branch (after its folds; see README) and continue down in d0
    p = Params(d0=1.86, rm=0.08, chi=0.8)
    o = find_orbit(p, "RL", guess=[0.8422, -0.8187, -2.7375])
    assert o.converged and o.stable
    return continue_orbit_palc(p, "d0", 1.80, guess=o.section_state)


def _mults(d0, guess):
    o = find_orbit(Params(d0=d0, rm=0.08, chi=0.8), "RL", guess=guess)
    assert o.converged
    return np.array([complex(*m) for m in o.multipliers]), o


def test_period_doubling_is_located_and_the_doubled_orbit_appears(leg3):
    pds = [s for s in leg3.special if s.kind == "period doubling"]
    assert len(pds) == 1
    d_pd, x_pd = pds[0].p, np.array(pds[0].x)
    # located to 1e-6: direct shooting just either side has the real multiplier either side of -1
    lo, _ = _mults(d_pd - 2e-6, x_pd)
    hi, _ = _mults(d_pd + 2e-6, x_pd)
    real_lo = lo[np.argmin(abs(lo + 1))].real
    real_hi = hi[np.argmin(abs(hi + 1))].real
    assert (real_lo + 1) * (real_hi + 1) < 0
    # the doubled orbit: on one side an RLRL orbit distinct from the RL one, at a distance
    # growing like sqrt(|d0 - d_pd|) (flip normal form); on the other side none near it
    from impactdamper.runtime.orbit import return_map_jacobian

    J = return_map_jacobian(x_pd, Params(d0=d_pd, rm=0.08, chi=0.8), "LR")
    w, V = np.linalg.eig(J)
    v = V[:, np.argmin(abs(w + 1))].real
    dist = {}
    for side in (-1, 1):
        for dd in (1e-5, 1e-4):
            p = Params(d0=d_pd + side * dd, rm=0.08, chi=0.8)
            single = find_orbit(p, "RL", guess=x_pd)
            double = find_orbit(p, "RLRL", guess=x_pd + 0.6 * np.sqrt(dd) * 10 * v)
            assert double.converged
            dist[side, dd] = np.linalg.norm(np.array(double.section_state) - np.array(single.section_state))
    doubled_side = -1 if dist[-1, 1e-4] > dist[1, 1e-4] else 1
    assert dist[doubled_side, 1e-4] > 1e-3 and dist[-doubled_side, 1e-4] < 1e-7
    assert dist[doubled_side, 1e-4] / dist[doubled_side, 1e-5] == pytest.approx(np.sqrt(10), rel=0.2)


@pytest.fixture(scope="module")
def rl_branch():
    return continue_orbit_palc(Params(d0=1.6, rm=0.08, chi=0.8), "d0", 2.4)


def test_rl_branch_folds_instead_of_jumping(rl_branch):
    kinds = [s.kind for s in rl_branch.special]
    assert kinds.count("fold") >= 1 and rl_branch.special[0].kind == "fold"
    assert 2.1 < rl_branch.special[0].p < 2.2  # where natural continuation loses it (README)
    # every point is a fixed point of the RL map at its own d0 (no row from an unrelated orbit):
    # consecutive points are close on the branch
    for a, b in zip(rl_branch.points, rl_branch.points[1:]):
        assert np.linalg.norm(np.append(b.x - a.x, b.p - a.p)) < 0.35


def test_neimark_sacker_has_a_complex_pair_crossing_the_unit_circle(rl_branch):
    ns = [s for s in rl_branch.special if s.kind == "Neimark-Sacker"]
    assert ns
    d_ns, x_ns = ns[0].p, np.array(ns[0].x)
    lo, _ = _mults(d_ns - 1e-5, x_ns)
    hi, _ = _mults(d_ns + 1e-5, x_ns)
    pair_lo = max(abs(m) for m in lo if abs(m.imag) > 1e-6)
    pair_hi = max(abs(m) for m in hi if abs(m.imag) > 1e-6)
    assert (pair_lo - 1) * (pair_hi - 1) < 0


def test_orbit_continue_flags_the_lost_branch(capsys):
    assert main(["orbit", "--d0", "1.6", "--rm", "0.08", "--chi", "0.8", "--continue", "2.0:2.4:0.1", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)["orbits"]
    assert rows[0]["converged"] and rows[1]["converged"]
    assert not any(r["converged"] for r in rows[2:])  # no row from another orbit after the loss
    assert all("branch lost" in r["message"] for r in rows[2:])


def test_grazing_stops_the_branch_where_the_pattern_changes():
    # the stable RRRLLL orbit at d0 = 0.4, rm = 0.15 continued down in d0: the secondary comes to
    # touch a wall between impacts; just before, the orbit exists; just after, it gains an impact
    p = Params(d0=0.4, rm=0.15, chi=0.8)
    br = continue_orbit_palc(p, "d0", 0.1, pattern="RRRLLL", guess=[1.876126, 1.328438, 0.293482])
    graze = [s for s in br.special if s.kind == "grazing"]
    assert len(graze) == 1 and br.special[-1] is graze[0]
    g = graze[0]
    assert g.info["min_gap_between_impacts"] < 1e-5
    before = find_orbit(p.with_(d0=g.p + 1e-4), "RRRLLL", guess=g.x)  # the branch comes down in d0
    after = find_orbit(p.with_(d0=g.p - 1e-4), "RRRLLL", guess=g.x)
    assert before.converged and not after.converged


def test_continue_cli_json_reports_the_fold(capsys):
    assert main(["continue", "--what", "analytic", "--d0", "2.0", "--rm", "0.08", "--chi", "0.8", "--to", "2.4",
                 "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    folds = [s for s in d["special_points"] if s["kind"] == "fold"]
    assert len(folds) == 1 and 2.2 < folds[0]["p"] < 2.3 and d["end"]


def test_continue_cli_rejects_an_empty_interval(capsys):
    assert main(["continue", "--d0", "1.6", "--rm", "0.08", "--chi", "0.8", "--to", "1.6"]) == 2
    assert capsys.readouterr().err.startswith("error:")
