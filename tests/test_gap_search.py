"""Impacts the first detection pass misses are found between the others with the flight model
(runtime/gap_search.py), checked against the blind simulator's own impact list (tests/blind_sim.py)."""
import math

import numpy as np
import pytest

import blind_catalogue as bc

from impactdamper.runtime import gap_search
from impactdamper.runtime.baseline import build_context
from impactdamper.runtime.recording import load_recording


def _truth_and_context(tmp_path, seed):
    runs = {}
    csv, rig, *_ = bc.write_for_test(tmp_path, seed, runs=runs)
    rec = load_recording(csv, rig)
    tp = runs["t_pre"]
    true = np.array([(i[0] - tp, i[5] - i[4]) for i in runs["on"].impacts if 0 <= i[0] - tp < bc.DURATION])
    return rec, true


def _matched(times, true_t, tol=2e-3):
    return np.array([np.min(np.abs(true_t - t)) < tol for t in times])


def test_dense_impacts_missed_by_the_local_windows_are_found_in_the_gaps(tmp_path):
    """Blind seed 2058 (0.1 % noise, three rigid impacts a period): the local windows miss one impact in
    ten to thirteen, each of about a tenth of a metre per second, because a neighbour's jump holds the
    window's maximum (7.7 % since 93be7f2, whose noise estimate is 1.09 x the true sigma where it was
    1.37 x: 10 % before); between the found impacts the flight model finds most of them, and nothing that
    is not one."""
    rec, true = _truth_and_context(tmp_path, 2058)
    big = true[np.abs(true[:, 1]) > 0.05, 0]
    first = build_context(rec, _gap_found=[])  # the first pass alone
    ctx = build_context(rec)
    missed_first = ~_matched(big, first.imp.t)
    missed_now = ~_matched(big, ctx.imp.t)
    assert missed_first.mean() > 0.05, missed_first.mean()  # the premise: the first pass leaves some to find
    assert missed_now.sum() < 0.5 * missed_first.sum(), (missed_now.sum(), missed_first.sum())
    added = np.setdiff1d(np.round(ctx.imp.t, 6), np.round(first.imp.t, 6))
    assert len(added) >= 0.5 * missed_first.sum()
    assert (~_matched(added, true[:, 0])).sum() <= 1
    assert ctx.impacts_between_others == len(added)  # what diagnose's JSON reports (baseline.impacts_between_others)


@pytest.mark.parametrize("seed", [2088])
def test_what_the_gaps_add_to_a_clean_recording_are_impacts(tmp_path, seed):
    """Blind seed 2088 (clean, 0.1 % noise): the first pass finds nearly every impact; whatever the gaps add
    is one of the simulator's impacts, and the impacts the recording shows are all found."""
    rec, true = _truth_and_context(tmp_path, seed)
    first = build_context(rec, _gap_found=[])
    ctx = build_context(rec)
    assert _matched(true[:, 0], first.imp.t).mean() > 0.95
    added = np.setdiff1d(np.round(ctx.imp.t, 6), np.round(first.imp.t, 6))
    assert _matched(added, true[:, 0]).all()
    assert _matched(true[:, 0], ctx.imp.t).mean() >= _matched(true[:, 0], first.imp.t).mean()


def test_at_ordinary_noise_the_gaps_give_impacts_and_almost_nothing_else(tmp_path):
    """Blind seed 110 (clean, 0.3 % white noise, about 29 impacts a second): between the found impacts the
    flight model finds the simulator's impacts the local windows missed (a threshold the tune halves' empty
    gaps, 4.4 at most on clean recordings, stay below), and next to nothing that is not one. (A strict xfail
    on the reproducible recording while the gaps' background let amplitude and phase drift: 6 detections beyond
    the allowance; it holds again with the harmonic motion about a centre.)"""
    rec, true = _truth_and_context(tmp_path, 110)
    first = build_context(rec, _gap_found=[])
    ctx = build_context(rec)
    added = np.setdiff1d(np.round(ctx.imp.t, 6), np.round(first.imp.t, 6))
    real = _matched(added, true[:, 0])
    assert real.sum() >= 8, (real.sum(), len(added))
    assert (~real).sum() <= 1
    assert _matched(true[:, 0], ctx.imp.t).sum() > _matched(true[:, 0], first.imp.t).sum() + 7


def test_the_flights_own_frequency_is_fitted_where_the_sheet_is_wrong(tmp_path):
    """Blind seed 2084 (0.3 % low-pass noise, a damper): the gaps' background has no term for an error of
    omega, so the frequency is fitted on the flights between found impacts. With the true sheet it agrees
    with sqrt(k / M) to 2 %; with the sheet's mass 25 % heavier than the simulator's it comes out
    sqrt(1.25) = 1.118 times the sheet's (the simulator's own frequency), and the gaps use it: it fits them
    better than the sheet's."""
    import json

    rec, _ = _truth_and_context(tmp_path, 2084)
    ctx = build_context(rec)
    assert abs(ctx.flight_omega / ctx.omega_rig - 1) < 0.02, ctx.flight_omega / ctx.omega_rig
    sheet = json.loads((tmp_path / "bc2084.json").read_text())
    sheet["primary_mass_kg"] *= 1.25
    heavy = tmp_path / "heavy.json"
    heavy.write_text(json.dumps(sheet))
    wrong = build_context(load_recording(tmp_path / "bc2084.csv", heavy))
    assert wrong.flight_omega / wrong.omega_rig == pytest.approx(math.sqrt(1.25), rel=0.01)
    assert wrong.flight_omega_taken and not ctx.flight_omega_taken


def test_a_fitted_frequency_that_fits_the_gaps_no_better_than_the_sheets_is_not_used(tmp_path):
    """Spent held-out seed 6597 (0.3 % white noise, 22 impacts a second on the paper's rig, the sheet's mass
    and stiffness the simulator's): over gaps of a fifth of a period the median residual is flat in omega within
    the noise and its minimum lies 3.2 % below sqrt(k / M), past OMEGA_AGREES, though the sheet's frequency fits
    the same gaps better in total. Taken, it misplaced the gaps' jumps (wrong sign, far from the impact, no
    flight of the loose mass allowing them) and left 15 of the simulator's 222 impacts missed, every one a
    jump of 0.064 m/s (three quarters of the median), and the free flights ran across them."""
    rec, true = _truth_and_context(tmp_path, 6597)
    ctx = build_context(rec)
    assert abs(math.log(ctx.flight_omega / ctx.omega_rig)) > gap_search.OMEGA_AGREES  # the premise
    assert not ctx.flight_omega_taken and ctx.flight_omega_drop < 0
    big = true[np.abs(true[:, 1]) > 0.03, 0]
    # timed to a few samples at this noise (the missed ones were 36 ms or more from any detection)
    assert (~_matched(big, ctx.imp.t, tol=4e-3)).sum() <= 2
    assert (~_matched(ctx.imp.t, true[:, 0], tol=4e-3)).sum() <= 2


def test_two_impacts_missed_in_one_gap_are_found_as_a_pair(tmp_path, monkeypatch):
    """Spent held-out seed 6141 (clean, 0.3 % white noise, 27 impacts a second on the paper's rig): the loose
    mass rides one wall and hits it two or three times before it crosses, and the local windows miss a third
    of the impacts. A gap holding two of them has no single jump an impact could make (the best sits between
    them with the wrong sign, and no flight of the loose mass allows it): tried as a pair, the gaps leave
    under 4 % of the simulator's impacts missed, and the free flights, fitted in the gaps between the found
    impacts, misfit about as the noise does; with single jumps only, the windows fall where impacts were
    missed and misfit several times the noise."""
    from impactdamper.runtime import gap_search

    rec, true = _truth_and_context(tmp_path, 6141)
    ctx = build_context(rec)
    monkeypatch.setattr(gap_search, "_best_jump_pair", lambda *a, **k: None)
    single = build_context(rec)
    missed = (~_matched(true[:, 0], ctx.imp.t)).sum()
    missed_single = (~_matched(true[:, 0], single.imp.t)).sum()
    assert missed < 0.04 * len(true), (missed, len(true))
    assert missed_single > 2 * missed, (missed_single, missed)
    assert ctx.groups["free_flight"].misfit < 1.3
    assert single.groups["free_flight"].misfit > 2.0
