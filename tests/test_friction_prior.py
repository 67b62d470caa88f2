"""The rig sheet's friction as a prior on the free-flight fit (baseline._hold_friction_to_sheet), and the
weak form's offset over the windows only (signal.WeakForm)."""
import sys
from pathlib import Path

import numpy as np
import pytest
from diagnose_catalogue import PAPER, simulate
from scipy.signal import savgol_filter

from impactdamper.runtime.signal import WeakForm, odd

sys.path.insert(0, str(Path(__file__).parent))
import blind_catalogue as bc  # noqa: E402


def _weak_form(seed=3):
    t, X = simulate(PAPER, duration=8, noise=2e-5, spikes=0, seed=seed)
    omega = (PAPER["k"] / PAPER["M"]) ** 0.5
    dt = t[1] - t[0]
    v = savgol_filter(X, odd(2 * np.pi / omega / 8 / dt), 3, deriv=1, delta=dt)
    return WeakForm(t, X, v, omega)


def test_prior_rows_give_the_gaussian_combination_of_fit_and_sheet():
    """The fit with the prior's rows equals the textbook combination of two Gaussians on the friction's
    three coefficients: the free fit's marginal (its covariance block) and the prior, precisions adding."""
    wf = _weak_form()
    theta, r, A = wf.fit()
    s = float(np.sqrt(np.mean((r * wf.norm) ** 2)))
    cov = np.linalg.inv(A.T @ A) * 4 * s**2  # the data's covariance, as the candidates form it
    blk = slice(wf.nh + 1, wf.nh + 4)
    free, S = theta[blk], cov[blk, blk]
    mean = free * np.array([1.3, 0.8, 1.2])  # a sheet 20-30 % off the fit
    sd = 0.1 * np.abs(mean)
    wf.set_friction_prior(mean, sd, s)
    held, _, A_p = wf.fit()
    P = np.linalg.inv(S)
    post_cov = np.linalg.inv(P + np.diag(1 / sd**2))
    post = post_cov @ (P @ free + mean / sd**2)
    assert held[blk] == pytest.approx(post, rel=1e-6)
    # and the covariance formed from the returned A holds the prior as well
    assert (np.linalg.inv(A_p.T @ A_p) * 4 * s**2)[blk, blk] == pytest.approx(post_cov, rel=1e-6)
    # with the prior far tighter than the data the sheet's values come out; far looser, the fit's
    wf.set_friction_prior(mean, sd * 1e-4, s)
    assert wf.fit()[0][blk] == pytest.approx(mean, rel=1e-4)
    wf.set_friction_prior(mean, sd * 1e4, s)
    assert wf.fit()[0][blk] == pytest.approx(free, rel=1e-4)


def test_an_even_spring_law_is_named_with_the_sheets_friction(tmp_path, capsys):
    """Blind tune seed 2102 (accelerometer, 0.3 %; the simulator's spring k (x + q x^2/L + r x^4/L^3),
    q 0.118): on a near-harmonic motion u^2 and u'^2 are both a constant and a second harmonic, so fitted
    freely the X'^2 friction term takes the even spring law's place; held to the sheet's friction
    (within its 10 %) it cannot, and the spring is named. (A strict xfail from 93be7f2, when the null
    model's closest simulation became the fitted damper's, 77 % of its impacts above the noise, until
    verdict.SEEN_MOMENTUM: they carry 99.9 % of the momentum.)"""
    import json

    from impactdamper.cli.main import main

    csv, rig, sheet, truth, t = bc.write_for_test(tmp_path, 2102)
    assert truth["label"] == "spring_nonlinearity" and truth["true"]["spring"]["form"] == "quad_quartic"
    out = tmp_path / "d.json"
    assert main(["diagnose", str(csv), "--rig", str(rig), f"--json={out}"]) == 0
    text = capsys.readouterr().out
    d = json.loads(out.read_text())
    assert d["verdict"]["effect"] == "spring_nonlinearity", d["verdict"]["explanation"]
    fr = d["baseline"]["friction"]
    # the text says the friction was held to the sheet's, with both values beside the fitted one
    assert "friction: fitted with the rig sheet's as a prior (tolerance 10 %)" in text
    assert f"from the rig sheet {sheet['friction']['beta']:.4g}" in text
    # each coefficient's prior width: the tolerance times the larger of |coefficient| and the floor
    for k in ("alpha", "beta", "gamma"):
        assert fr["prior_sd"][k] >= 0.1 * abs(sheet["friction"][k]) * (1 - 1e-12)
    true_beta = truth["nondim"]["beta"]
    # freely fitted, beta is pulled far off (by the spring's q x0 / L, about 0.05) ...
    assert abs(fr["fitted_without_sheet"]["beta"] - true_beta) > 0.01
    # ... and the sheet gives only its tolerance
    assert fr["sheet"]["beta"] == pytest.approx(true_beta, rel=0.1001)
    # the spring law's range is the motion's (units x0, about its centre): an integrated recording's
    # offset no longer runs off between its ends (the offset's knots span the windows only)
    spring = next(c for c in d["candidates"] if c["effect"] == "spring_nonlinearity")["params"]
    amp = truth["stats_effect_on"]["amplitude_m"] / truth["true"]["x0"]
    assert abs(spring["displacement_centre"]) < 0.5
    assert spring["displacement_half_range"] == pytest.approx(amp, rel=0.3)
    json.dumps(d)  # the output stays JSON


def test_offset_coefficients_stay_on_the_motions_scale_when_the_ends_are_left_out():
    """An integrated recording's ends are left out of the windows: the offset's basis must not reach where
    no window sees it (its coefficients ran to thousands of metres on the blind tune half's bc2024)."""
    t, X = simulate(PAPER, duration=10, noise=1e-5, spikes=0, seed=5)
    omega = (PAPER["k"] / PAPER["M"]) ** 0.5
    period = 2 * np.pi / omega
    dt = t[1] - t[0]
    v = savgol_filter(X, odd(period / 8 / dt), 3, deriv=1, delta=dt)
    ends = (t - t[0] < 4 * period) | (t[-1] - t < 4 * period)
    wf = WeakForm(t, X, v, omega, keep_mask=~ends, knots=2 * period, smooth_offset=True)
    theta, _, _ = wf.fit()
    lo, hi = X.min(), X.max()
    assert np.all((theta[: wf.nh] > lo - (hi - lo)) & (theta[: wf.nh] < hi + (hi - lo)))
    inside = ~ends
    off = wf.offset(theta, t[inside])
    assert np.all((off > lo) & (off < hi))
