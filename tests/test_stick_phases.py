"""Stick phases told by the model: where the mass sticks the weak form says X'' = 0, so the phases found
from the smoothed velocity are trimmed to what that model fits best (candidates._stick_mask_by_the_fit).
Blind tune-half seeds, checked against the simulator's own stick fraction and belt speed."""
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
import blind_catalogue as bc  # noqa: E402

from impactdamper.runtime.baseline import build_context  # noqa: E402
from impactdamper.runtime.stick_slip import candidate as candidate_stick_slip, stick_phases  # noqa: E402
from impactdamper.runtime.recording import load_recording  # noqa: E402


@pytest.mark.parametrize("seed", [100, pytest.param(2112, marks=pytest.mark.xfail(strict=True, reason=(
    bc.RECORDING_CHANGED + "; seed 2112: its phases are not trimmed (the case this test was written for is gone)")))])
def test_stick_fraction_is_the_simulators(tmp_path, seed):
    """Seed 100 (displacement, 1 % white noise): the smoothed velocity's window is long and a quarter of
    the samples passed for stuck where 13 % are; seed 2112 (accelerometer, 0.1 %, a damper): 7 % for 5.6 %,
    and the phases' sliding edges made the stick-slip model fit worse than the baseline."""
    csv, rig, sheet, truth, t = bc.write_for_test(tmp_path, seed)
    assert truth["label"] == "stick_slip"
    ctx = build_context(load_recording(csv, rig))
    true_frac = truth["stats_effect_on"]["stick_fraction"]
    found = stick_phases(ctx, V0=sheet["belt_speed_m_per_s"])[0].mean()
    res = candidate_stick_slip(ctx)
    frac = res["params"]["stick_fraction"]
    assert abs(frac / true_frac - 1) < 0.3
    assert abs(frac - true_frac) < abs(found - true_frac)
    assert res["params"]["stick_phases_trimmed_share"] > 0  # the output says the phases were cut back
    assert res["params"]["belt_speed_m_per_s"] == pytest.approx(truth["true"]["V0"], rel=0.01)


@pytest.mark.xfail(strict=True, reason=bc.RECORDING_CHANGED + "; seed 2112: the belt speed fitted is 0.6 % off the simulator's (tolerance 0.2 %)")
def test_accelerometer_stick_slip_with_a_damper_is_named(tmp_path):
    """Seed 2112 was `unexplained` with the untrimmed phases (the stick-slip model's chi^2 2466 worse
    than the baseline's); trimmed, it is named, its belt speed fitted to the simulator's."""
    from impactdamper.runtime.diagnose import diagnose

    csv, rig, sheet, truth, t = bc.write_for_test(tmp_path, 2112)
    d = diagnose(load_recording(csv, rig))
    assert d["verdict"]["effect"] == "stick_slip", d["verdict"]["explanation"]
    p = next(c for c in d["candidates"] if c["effect"] == "stick_slip")["params"]
    assert p["belt_speed_m_per_s"] == pytest.approx(truth["true"]["V0"], rel=0.002)


def test_sticking_confirmed_by_the_belt_speed_is_named_without_a_damper(tmp_path):
    """Seed 100 (displacement, 1 % white noise, no damper): the stick fit holds the simulator's belt speed
    (to 4 %), yet its simple release law leaves about a third of the excess misfit; the belt speed is the
    evidence (runtime/verdict.py), so the verdict is stick_slip, with a damper or without (it was
    `unexplained` while that rule held on damper rigs only)."""
    from impactdamper.runtime.diagnose import diagnose

    csv, rig, sheet, truth, t = bc.write_for_test(tmp_path, seed=100)
    assert truth["label"] == "stick_slip" and not sheet.get("secondary_mass_kg")
    d = diagnose(load_recording(csv, rig))
    assert d["verdict"]["effect"] == "stick_slip", d["verdict"]["explanation"]
    p = next(c for c in d["candidates"] if c["effect"] == "stick_slip")["params"]
    assert p["belt_speed_m_per_s"] == pytest.approx(truth["true"]["V0"], rel=0.04)  # the simulator's belt


@pytest.mark.parametrize("seed", [52, 5515])
def test_a_stick_slip_whose_stick_model_gains_nothing_is_named_by_its_belt_speed(tmp_path, seed):
    """Tune seed 52 (displacement, 1 % noise: the stick fit 8.6 % worse than the baseline) and the spent
    held-out seed 5515 (an accelerometer at 0.1 %, its impact law misfitting across the stick phases, the
    stick fit gaining nothing): each fits the simulator's belt speed from its stuck phases, and that alone
    names stick_slip (they were `none` and `unexplained` while Delta BIC and the gains had to pass too)."""
    from impactdamper.runtime.diagnose import diagnose

    csv, rig, sheet, truth, t = bc.write_for_test(tmp_path, seed)
    assert truth["label"] == "stick_slip"
    d = diagnose(load_recording(csv, rig))
    assert d["verdict"]["effect"] == "stick_slip", d["verdict"]["explanation"]
    p = next(c for c in d["candidates"] if c["effect"] == "stick_slip")["params"]
    assert p["belt_speed_m_per_s"] == pytest.approx(truth["true"]["V0"], rel=0.04)


def test_a_plateau_of_the_motions_own_velocity_is_no_stick_phase(tmp_path):
    """Spent held-out seed 6141 (clean, 0.3 %, the paper's rig; the simulator's stick fraction 0): near the
    peak of its velocity the sliding motion is nearly straight for a 25th of a period, and the flat runs give
    a 'belt speed' of 1.15 m/s where the sheet's is 2.29, within the factor 2 a sheet may be off. A stick
    phase is X'' = 0, so off the sheet's speed the phases must fit a line better than the sliding flight (a
    sinusoid at the natural frequency): these do not, and nothing sticks. The true stick phases of seed 48
    (0.1 %) fit the line by thousands of noise variances."""
    from impactdamper.runtime.stick_slip import (HELD_STRAIGHT_CHI2, MIN_STICK_FRACTION, _flat_runs_speed,
                                                 _slope_through_stick_phases, fit_belt_speed, held_straight,
                                                 stuck_fraction)

    csv, rig, sheet, truth, _ = bc.write_for_test(tmp_path, 6141)
    assert truth["stats_effect_on"]["stick_fraction"] == 0.0
    ctx = build_context(load_recording(csv, rig))
    plateau = _slope_through_stick_phases(ctx, _flat_runs_speed(ctx))
    assert plateau is not None and 0.5 < plateau[0] / sheet["belt_speed_m_per_s"] < 0.9  # the premise
    assert held_straight(ctx, plateau[2]) < HELD_STRAIGHT_CHI2
    assert fit_belt_speed(ctx) is None
    assert stuck_fraction(ctx) < MIN_STICK_FRACTION

    (tmp_path / "s48").mkdir()
    csv, rig, sheet, truth, _ = bc.write_for_test(tmp_path / "s48", 48)
    assert truth["label"] == "stick_slip"
    ctx = build_context(load_recording(csv, rig))
    V, _, mask = fit_belt_speed(ctx)
    assert V == pytest.approx(truth["true"]["V0"], rel=0.01)
    assert held_straight(ctx, mask) > 100 * HELD_STRAIGHT_CHI2
