"""The damper design study (runtime/design.py): the optimiser against brute force, common random
numbers, the quantile interval, the Pareto front, and the command's input errors."""
import itertools
import json
import subprocess
import sys

import numpy as np
import pytest

from impactdamper.runtime.design import (Design, Material, Problem, cases_of, draw_samples, evaluate, optimise,
                                         pareto_front, quantile_ci)

SMALL = Problem(rm_range=(0.08, 0.16), d0_range=(0.4, 2.0), materials=(Material("steel", 0.7, 0.05),), periods=100)


def test_common_random_numbers_and_chi_draws():
    s = draw_samples(SMALL, 6, seed=3)
    a = cases_of(Design(0.1, 1.0, "steel"), SMALL, s)
    b = cases_of(Design(0.15, 1.6, "steel"), SMALL, s)
    # every design sees the same restitution, friction and start in sample j
    for ca, cb in zip(a, b):
        assert ca["chi"] == cb["chi"] and ca["alpha"] == cb["alpha"] and ca["start"] == cb["start"]
    # chi = mean + sd z, friction within +-10 % of nominal, starts in equal shares
    np.testing.assert_allclose([c["chi"] for c in a], 0.7 + 0.05 * s.chi_z)
    assert all(abs(c["gamma"] / SMALL.friction["gamma"] - 1) <= 0.1 for c in a)
    assert s.start.count("rest") == s.start.count("limit-cycle") == 3
    # a limit-cycle start is the grown uncontrolled oscillation: amplitude near A1 of its own friction
    lc = [st for st, kind in zip(s.start_state, s.start) if kind == "limit-cycle"]
    assert all(1.5 < np.hypot(x1, y1) < 4.0 for x1, y1, _, _ in lc)


def test_quantile_interval_covers_the_true_quantile():
    # the 0.9 quantile of U(0, 1) is 0.9; a 95 % bootstrap interval from 400 draws should hold it
    rng = np.random.default_rng(1)
    val, lo, hi = quantile_ci(rng.uniform(size=400), 0.9, seed=2)
    assert lo <= 0.9 <= hi and hi - lo < 0.1 and abs(val - 0.9) < 0.05
    # failed runs count as worst
    v = np.array([0.1, 0.2, np.nan, 0.3])
    assert quantile_ci(v, 0.95)[0] == np.inf


def test_pareto_front():
    s = [dict(rm=0.08, amplitude_q=0.9, feasible=True), dict(rm=0.1, amplitude_q=0.95, feasible=True),
         dict(rm=0.12, amplitude_q=0.5, feasible=True), dict(rm=0.15, amplitude_q=0.4, feasible=False),
         dict(rm=0.16, amplitude_q=0.45, feasible=True)]
    assert [x["rm"] for x in pareto_front(s)] == [0.08, 0.12, 0.16]


def test_optimiser_finds_the_brute_force_optimum():
    """Coarse grid + refinement against every design of the finest grid it can reach."""
    samples = draw_samples(SMALL, 4, seed=0)
    opt = optimise(SMALL, samples, n_rm=3, n_d0=5, levels=2, keep=3)
    drm, dd0 = opt["spacing"]["rm"], opt["spacing"]["d0"]
    fine = [Design(round(rm, 10), round(d0, 10), "steel")
            for rm, d0 in itertools.product(np.arange(0.08, 0.16 + 1e-9, drm), np.arange(0.4, 2.0 + 1e-9, dd0))]
    assert len(fine) == 9 * 17
    brute = min((e.summary(SMALL) for e in evaluate(fine, SMALL, samples)), key=lambda s: (s["amplitude_q"], s["rm"]))
    best = opt["best"]
    # the refined designs lie on the fine grid, so the optimiser can only tie or lose
    assert best["amplitude_q"] >= brute["amplitude_q"] - 1e-12
    same_value = abs(best["amplitude_q"] - brute["amplitude_q"]) < 1e-12
    near = abs(best["rm"] - brute["rm"]) <= drm + 1e-9 and abs(best["d0"] - brute["d0"]) <= dd0 + 1e-9
    assert same_value or near, (best, brute)
    assert len(opt["evaluations"]) < len(fine) / 2  # and it got there with far fewer simulations


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "impactdamper", "design", *args], capture_output=True, text=True)


@pytest.mark.parametrize("args, message", [
    (["--material", "steel:0.7"], "--material must be NAME=MEAN:SD"),
    (["--rm", "0.2:0.1"], "rm must be LOW:HIGH"),
    (["--starts", "running"], "--starts must be a list of"),
    (["--quantile", "1.5"], "quantile must be <= 1"),
])
def test_design_input_errors(args, message):
    r = _cli(*args)
    assert r.returncode == 2 and message in r.stderr and r.stderr.startswith("error:")


def test_design_command_end_to_end(tmp_path):
    r = _cli("--rm", "0.1:0.15", "--d0", "0.8:1.6", "--material", "steel=0.7:0.05", "--samples", "2",
             "--verify-samples", "4", "--grid", "2x2", "--levels", "0", "--periods", "60", "--quiet",
             "--out", str(tmp_path), "--format", "pdf", "--json")
    assert r.returncode == 0, r.stderr
    j = json.loads(r.stdout)
    picks = {(p["rm"], p["d0"]) for p in j["paper_pick"].values() if p} - {(j["recommended"]["rm"], j["recommended"]["d0"])}
    assert j["recommended"]["material"] == "steel" and j["simulations"] == 4 * 2 + 4 * (1 + len(picks))
    # SI beside non-dimensional, from the paper's rig: m = rm M, d = 2 d0 x0
    rec = j["recommended"]
    assert rec["secondary_mass_kg"] == pytest.approx(rec["rm"] * 0.56)
    assert rec["clearance_mm"] == pytest.approx(2 * rec["d0"] * 10.0)
    assert (tmp_path / "pareto.pdf").read_bytes()[:4] == b"%PDF"
    assert len((tmp_path / "designs.csv").read_text().splitlines()) == 1 + 4


def test_interrupted_study_resumes_with_the_same_result(tmp_path, monkeypatch):
    """A study killed mid-way (its store cut after a few designs, the last line half written) resumes:
    only the missing designs are simulated, and the result equals an uninterrupted run's."""
    import impactdamper.runtime.design as design

    kw = dict(n_samples=2, n_verify=4, n_rm=2, n_d0=3, levels=1, keep=1)
    full = design.study(SMALL, store_dir=tmp_path / "a", **kw)
    lines = (tmp_path / "a" / "evaluations.jsonl").read_text().splitlines()
    (tmp_path / "b").mkdir()
    (tmp_path / "b" / "evaluations.jsonl").write_text("\n".join(lines[:3]) + "\n" + lines[3][:40])
    simulated = []
    real = design._evaluate_now
    monkeypatch.setattr(design, "_evaluate_now", lambda ds, *a: simulated.extend(ds) or real(ds, *a))
    again = design.study(SMALL, store_dir=tmp_path / "b", **kw)
    assert len(simulated) == len(lines) - 3
    assert again["winner"] == full["winner"]
    key = lambda s: (s["material"], s["rm"], s["d0"])  # noqa: E731
    assert sorted(map(key, again["optimisation"]["summaries"])) == sorted(map(key, full["optimisation"]["summaries"]))
    a = {key(s): s["amplitude_q"] for s in full["optimisation"]["summaries"]}
    assert all(a[key(s)] == s["amplitude_q"] for s in again["optimisation"]["summaries"])
    assert again["verification"][0]["quantile_ci"] == full["verification"][0]["quantile_ci"]
