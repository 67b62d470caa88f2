"""Signal preparation (runtime/signal.py) and impact detection (runtime/impacts.py) against independent facts:
a filter's autocorrelation computed from its impulse response, a harmonic motion whose velocity jumps at known
times (written here, not by runtime/), a belt speed the simulator was given, an accelerometer's signal made by
differentiating an independent simulation."""
import json
import math

import numpy as np
import pytest
from diagnose_catalogue import PAPER, simulate, write
from scipy.signal import butter, lfilter
from synthetic import jumping_flight

from impactdamper.runtime.diagnose import diagnose
from impactdamper.runtime.impacts import detect_impacts, visibility
from impactdamper.runtime.recording import load_recording
from impactdamper.runtime.noise import estimate_noise

FS, OMEGA, A = 2000.0, 36.9, 0.02


def _sine(n):
    t = np.arange(n) / FS
    return t, A * np.sin(OMEGA * t)


@pytest.mark.parametrize("kind", ["white", "band-limited"])
def test_noise_level_and_correlation(kind):
    t, x = _sine(16000)
    e = np.random.default_rng(3).standard_normal(len(t))
    b, a = butter(2, 0.2) if kind == "band-limited" else ([1.0], [1.0])
    e = lfilter(b, a, e)
    e *= 40e-6 / e.std()
    nm = estimate_noise(x + e, 2 * math.pi / OMEGA, 1 / FS)
    assert nm.sigma == pytest.approx(40e-6, rel=0.12)
    # the filter's own lag-1 autocorrelation, from its impulse response
    h = lfilter(b, a, np.r_[1.0, np.zeros(400)])
    rho1 = float(np.dot(h[:-1], h[1:]) / np.dot(h, h))
    got = nm.rho[1] if len(nm.rho) > 1 else 0.0
    assert got == pytest.approx(rho1, abs=0.06)
    assert (nm.kind == "white") == (kind == "white")


@pytest.mark.parametrize("kind", ["ar1 0.9", "low-pass 120 Hz", "low-pass 120 Hz, quantized"])
def test_noise_below_the_smoothers_band(kind):
    """Noise whose spectrum falls inside the motion's band (where no local fit can tell it from motion):
    its variance from the spectral shape measured above it, not a flat continuation (which gives
    0.55-0.75 of the true sigma for these)."""
    t, x = _sine(20000)
    e = np.random.default_rng(5).standard_normal(len(t))
    b, a = ([1.0], [1.0, -0.9]) if kind.startswith("ar1") else butter(2, 120 / (FS / 2))
    e = lfilter(b, a, e)
    e *= 40e-6 / e.std()
    y = x + e
    if "quantized" in kind:
        q = 2.2 * A / 2**11  # an 11-bit converter over 1.1 x the range
        y = np.round(y / q) * q
    nm = estimate_noise(y, 2 * math.pi / OMEGA, 1 / FS)
    true = float(np.std(y - x))
    assert nm.sigma == pytest.approx(true, rel=0.25)


def _lowpass_noise(rng, n, knee):
    e = lfilter(*butter(2, knee / (FS / 2)), rng.standard_normal(n))
    return e * 40e-6 / e.std()


@pytest.mark.parametrize("knee", [90.0, 130.0])
def test_noise_knee_below_the_cubics_band_measured_between_impacts(knee):
    """A sensor's 2nd-order low-pass knee below the local cubic's band: from the cubic's residual alone the
    level is only a lower bound (0.8-0.93 x here); once the impacts are known (exclude), the spectrum is
    measured further down between them and the level is the true one (the noise's sample spread)."""
    rng = np.random.default_rng(int(knee))
    period = 2 * math.pi / OMEGA
    t, x, jumps = jumping_flight(20.0, 0.1, rng, OMEGA, A, FS)
    e = _lowpass_noise(rng, len(t), knee)
    t0 = np.arange(len(t)) / FS
    assert estimate_noise(A * np.sin(OMEGA * t0) + e, period, 1 / FS).lower_bound
    near = np.zeros(len(t), bool)
    near[jumps] = True
    nm = estimate_noise(x + e, period, 1 / FS, exclude=near)
    assert not nm.lower_bound
    assert nm.sigma == pytest.approx(40e-6, rel=0.12)


@pytest.mark.parametrize("omega", [36.9, 62.0])
def test_noise_level_claimed_measured_only_when_it_is(omega):
    """Knees from 40 to 130 Hz on two rigs: wherever the level is not flagged a lower bound it is the true
    one to 15 %; where the band measured between impacts still starts above the knee, it is flagged."""
    period = 2 * math.pi / omega
    for knee in (40.0, 70.0, 90.0, 110.0, 130.0):
        rng = np.random.default_rng(int(knee + omega))
        t, x, jumps = jumping_flight(20.0, 0.1, rng, omega, A, FS)
        near = np.zeros(len(t), bool)
        near[jumps] = True
        nm = estimate_noise(x + _lowpass_noise(rng, len(t), knee), period, 1 / FS, exclude=near)
        assert nm.lower_bound or nm.sigma == pytest.approx(40e-6, rel=0.15), knee
    assert nm.sigma == pytest.approx(40e-6, rel=0.15)  # 130 Hz: measured on both rigs
    assert not nm.lower_bound


def test_velocity_jumps_found_and_no_false_ones():
    rng = np.random.default_rng(7)
    period = 2 * math.pi / OMEGA
    sigma = 0.003 * A  # 0.3 % of the amplitude
    t, x, jumps = jumping_flight(4.0, 0.1, rng, OMEGA, A, FS)  # 14 % of the peak velocity: a damper impact
    xn = x + sigma * rng.standard_normal(len(x))
    peaks, walls, _ = detect_impacts(t, xn, period, estimate_noise(xn, period, 1 / FS, kinks=True))
    hit = [np.min(np.abs(peaks - j)) <= 3 for j in jumps]
    assert np.mean(hit) > 0.9
    assert len(peaks) <= len(jumps) + 1
    t, x, _ = jumping_flight(4.0, 0.0, rng, OMEGA, A, FS)
    xn = x + sigma * rng.standard_normal(len(x))
    assert len(detect_impacts(t, xn, period, estimate_noise(xn, period, 1 / FS))[0]) <= 1


@pytest.mark.parametrize("level", [0.003, 0.01])
def test_impact_visibility_bounds_what_the_detector_finds(level):
    """impacts.visibility (each jump over its standard error, from the noise model alone) against the
    detector run on the noisy motion: the detector finds about as many as are expected visible.
    At 1 % noise a damper-sized jump (0.1 m/s, 14 % of the peak velocity) is mostly invisible."""
    rng = np.random.default_rng(11)
    period = 2 * math.pi / OMEGA
    t, x, jumps = jumping_flight(4.0, 0.1, rng, OMEGA, A, FS)
    xn = x + level * A * rng.standard_normal(len(x))
    noise = estimate_noise(xn, period, 1 / FS, kinks=True)
    peaks, _, _ = detect_impacts(t, xn, period, noise)
    found = np.mean([len(peaks) > 0 and np.min(np.abs(peaks - j)) <= 3 for j in jumps])
    vis = visibility(t[jumps], np.full(len(jumps), 0.1), period, 1 / FS, noise, len(t))
    assert vis["impacts"] == len(jumps)
    assert found <= vis["visible_fraction"] + 0.2
    assert found >= vis["visible_fraction"] - 0.2
    if level == 0.003:
        assert vis["visible_fraction"] > 0.9
    else:
        assert vis["visible_fraction"] < 0.5


def test_visibility_by_momentum_sees_past_a_chatter_of_tiny_impacts():
    """A run of large impacts (0.1 m/s) with three times as many tiny ones (1e-5 m/s, as a simulation
    chattering on a wall makes): by count a quarter is visible, by momentum nearly all."""
    rng = np.random.default_rng(3)
    period = 2 * math.pi / OMEGA
    t, x, jumps = jumping_flight(4.0, 0.1, rng, OMEGA, A, FS)
    noise = estimate_noise(x + 0.001 * A * rng.standard_normal(len(x)), period, 1 / FS, kinks=True)
    tiny = t[jumps][:-1, None] + np.array([0.2, 0.4, 0.6]) * np.diff(t[jumps])[:, None]
    times = np.concatenate([t[jumps], tiny.ravel()])
    dv = np.concatenate([np.full(len(jumps), 0.1), np.full(tiny.size, 1e-5)])
    order = np.argsort(times)
    vis = visibility(times[order], dv[order], period, 1 / FS, noise, len(t))
    big_share = 0.1 * len(jumps) / dv.sum()  # the large ones' share of the momentum
    assert vis["visible_fraction"] == pytest.approx(len(jumps) / len(dv), abs=0.05)
    assert vis["visible_momentum_fraction"] == pytest.approx(big_share, abs=0.05)


def test_belt_speed_is_fitted_not_read(tmp_path):
    rig = dict(PAPER, V0=0.66)
    t, X = simulate(rig, effect="stick_slip", magnitude=0.1, noise=2e-5, seed=4)
    csv = write(tmp_path, "stick", t, X, dict(rig, V0=0.80))  # the sheet is 21 % off
    d = diagnose(load_recording(csv))
    assert d["verdict"]["effect"] == "stick_slip"
    p = next(c for c in d["candidates"] if c["effect"] == "stick_slip")["params"]
    assert p["belt_speed_m_per_s"] == pytest.approx(0.66, rel=0.03)
    assert p["belt_speed_sheet_m_per_s"] == pytest.approx(0.80)
    assert "from the rig sheet: belt_speed_sheet_m_per_s" in d["verdict"]["explanation"]


def test_clean_accelerometer_recording_with_drift_is_none(tmp_path):
    from scipy.interpolate import CubicSpline

    t, X = simulate(PAPER, duration=10, noise=0.0, spikes=0, seed=1)
    a = CubicSpline(t, X)(t, 2)
    rng = np.random.default_rng(2)
    a = a + 0.001 * 0.5 * np.ptp(a[len(a) // 2:]) * rng.standard_normal(len(a)) + 1.5 * np.sin(2 * np.pi * t / 41)
    csv = tmp_path / "acc.csv"
    np.savetxt(csv, np.column_stack([t, a]), delimiter=",", header="time_s,acceleration_m_per_s2", comments="",
               fmt="%.10g")
    (tmp_path / "acc.json").write_text(json.dumps({"primary_mass_kg": PAPER["M"], "spring_stiffness_N_per_m": PAPER["k"],
                                                   "belt_speed_m_per_s": PAPER["V0"], "static_offset_m": PAPER["x0"]}))
    d = diagnose(load_recording(csv))
    assert d["verdict"]["effect"] == "none", d["verdict"]
    assert d["baseline"]["params"]["alpha"] == pytest.approx(PAPER["alpha"], rel=0.1)
    # a general spring law is read over the displacement the fitted windows cover: the motion's own range
    # (in units x0), not the integrated recording's ends, where the offset is free and wanders off
    half_range = 0.5 * np.ptp(X[len(X) // 4:]) / PAPER["x0"]
    spring = next(c for c in d["candidates"] if c["effect"] == "spring_nonlinearity")
    assert spring["params"]["displacement_half_range"] == pytest.approx(half_range, rel=0.3)


def test_despiker_removes_spikes_and_leaves_impact_kinks_alone():
    """0.1 % AR(1) noise: velocity jumps of 0.1 m/s (a damper's impacts) and eight spikes of 15 % of the
    amplitude, one or two samples wide. Every spike sample is found and no other; the impacts' jumps
    fitted on the despiked signal are unbiased (interpolating over a kink took a tenth of each away)."""
    from impactdamper.runtime.impacts import fit_impacts
    from impactdamper.runtime.signal import despike

    rng = np.random.default_rng(5)
    period = 2 * math.pi / OMEGA
    t, x, jumps = jumping_flight(6.0, 0.1, rng, OMEGA, A, FS)
    w = lfilter([1.0], [1.0, -0.8], rng.standard_normal(len(x)))  # AR(1): smooth noise makes kinks look sharp
    xn = x + 0.001 * A * w / w.std()
    where = rng.choice(np.arange(50, len(x) - 50), 8, replace=False)
    spiked = set()
    for i, w in zip(where, [1, 2, 1, 1, 2, 1, 1, 1]):
        xn[i:i + w] += rng.choice([-1, 1]) * 0.15 * A
        spiked |= set(range(i, i + w))
    cleaned, found = despike(xn, OMEGA, 1 / FS, keep_kinks=True)
    assert set(found.tolist()) == spiked
    noise = estimate_noise(cleaned, period, 1 / FS, kinks=True)
    peaks, walls, W = detect_impacts(t, cleaned, period, noise)
    imp = fit_impacts(t, cleaned, peaks, walls, W, noise=noise)
    true = np.array([0.1 if k % 2 == 0 else -0.1 for k in range(len(jumps))])  # alternating walls
    near = [np.argmin(np.abs(t[jumps] - ti)) for ti in imp.t]
    assert np.median(imp.dv / true[near]) == pytest.approx(1.0, abs=0.02)
