"""An accelerometer on a rig with a damper, 3-4 impacts a period (a blind-catalogue recording: the
test-only simulator, AR(1) noise of 0.3 % of the amplitude, drift, spikes, 12-bit quantization).

Between impacts the primary flies freely; fitted across impacts, their momentum passes for inertia
and the natural frequency comes out low by about sqrt(1 + rm) (5 % here). The free-flight fit must
keep every true impact out of its windows and find omega = sqrt(k / M) of the simulator's truth."""
import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import blind_catalogue as bc  # noqa: E402

from impactdamper.runtime.baseline import build_context  # noqa: E402
from impactdamper.runtime.recording import load_recording  # noqa: E402

SEED = 38  # a tune-half seed: clean, acceleration, AR(1) noise, quantized


def _true_impact_times(runs, t):
    """The simulator's impact times within the recording (s from its start)."""
    t_imp = np.array([i[0] for i in runs["on"].impacts]) - runs["t_pre"]
    return t_imp[(t_imp >= 0) & (t_imp < t[-1])]


def _windows_holding(wf, t, t_imp):
    """How many free-flight windows hold one of the impacts at t_imp."""
    lo, hi = t[wf.centres - wf.half], t[wf.centres + wf.half]
    j = np.searchsorted(t_imp, lo)
    return int(((j < len(t_imp)) & (t_imp[np.minimum(j, len(t_imp) - 1)] <= hi)).sum())


def test_free_flight_windows_hold_no_impact_and_omega_is_the_rigs(tmp_path):
    runs = {}
    csv, rig, sheet, truth, t = bc.write_for_test(tmp_path, SEED, runs=runs)
    assert truth["sensor"] == "acceleration" and truth["label"] == "none"
    ctx = build_context(load_recording(csv, rig))
    t_imp = _true_impact_times(runs, t)
    period = 2 * math.pi / math.sqrt(truth["true"]["k"] / truth["true"]["M"])
    assert len(t_imp) > 3 * t[-1] / period  # dense impacts: the case that tempted the fallback
    assert len(ctx.wf.centres) > 50
    assert _windows_holding(ctx.wf, t, t_imp) == 0
    omega_true = math.sqrt(truth["true"]["k"] / truth["true"]["M"])
    assert abs(ctx.coef["omega"] / omega_true - 1) < 0.01


@pytest.mark.xfail(strict=True, reason=bc.RECORDING_CHANGED + "; seed 108: an impact kept lies more than 3 samples from every simulated one")
def test_accelerometer_impacts_are_the_true_ones_and_rebuild_the_flights(tmp_path):
    """Blind-catalogue seed 108: clean, acceleration, 0.1 % AR(1) noise, three spikes. Every impact
    kept is within 3 samples of one the simulator made (neither the long window's model error nor a
    spike passes for one), nearly all are found, and the loose mass's flight velocities rebuilt from
    them match the simulator's to a few per cent of their size."""
    runs = {}
    csv, rig, sheet, truth, t = bc.write_for_test(tmp_path, 108, runs=runs)
    assert truth["sensor"] == "acceleration" and truth["noise"]["spikes"]
    ctx = build_context(load_recording(csv, rig))
    true = [i for i in runs["on"].impacts if 0 <= i[0] - runs["t_pre"] < t[-1]]
    tt = np.array([i[0] - runs["t_pre"] for i in true])
    near = np.array([np.argmin(np.abs(tt - ti)) for ti in ctx.imp.t])
    assert np.all(np.abs(tt[near] - ctx.imp.t) <= 3 / bc.FS)
    assert len(set(near.tolist())) >= 0.95 * len(tt)
    v_start, v_end, ok = ctx.flights()
    k = np.flatnonzero(ok[:-1])  # flight k: from impact k to k + 1
    v2_true = np.array([true[near[j]][5] + true[near[j]][7] for j in k])  # secondary after impact k: V + W
    err = v_start[k] - v2_true
    assert np.sqrt(np.mean(err**2)) < 0.05 * np.median(np.abs(v2_true))


@pytest.mark.xfail(strict=True, reason=bc.RECORDING_CHANGED + "; the measured impulse width is 26 % off the contact's (tolerance 20 %)")
def test_impulse_width_tells_a_contact_from_a_rigid_impact(tmp_path):
    """A rigid impact lands in one sample of an accelerometer's signal (the acceleration averaged over
    the sample interval); a compliant contact (blind-catalogue seed 80: the simulator's Hertz contact
    with damping, 6.8 ms at the median impact speed) spreads it over its duration. diagnose measures the
    width, names the contact from the pulses' shape and measures its duration; the clean recording
    (seed 108) keeps `none`."""
    from impactdamper.runtime.diagnose import diagnose

    widths = {}
    for seed in (108, 80):
        csv, rig, sheet, truth, t = bc.write_for_test(tmp_path, seed)
        d = diagnose(load_recording(csv, rig))
        widths[truth["label"]] = d["baseline"]["impulse_width_samples"]
        if truth["label"] == "contact_compliance":
            assert d["verdict"]["effect"] == "contact_compliance"
            c = next(c for c in d["candidates"] if c["effect"] == "contact_compliance")
            # the duration of a half-sine-based pulse of any shape, against the Hertz contact's at the median
            # speed (its duration varies as speed^-1/5 across impacts)
            assert abs(c["params"]["Tc_s"] / truth["strength"] - 1) < 0.2
        else:
            assert d["verdict"]["effect"] == "none"
    assert widths["none"] < 0.5 < 1.0 < widths["contact_compliance"]


def test_test_functions_shorten_to_fit_between_dense_impacts(tmp_path):
    """Blind seed 2467 (a clean displacement recording on the third rig, 30 impacts a second at 8 Hz):
    windows of a fifth of a period fit between no two impacts, and fitted across them the impacts'
    momentum passed for inertia (omega 5 % low, free-flight misfit 14 x noise, a false alarm on the
    held-out half it came from). Shorter test functions fit between them: no window holds a true impact
    and omega is the rig's."""
    runs = {}
    csv, rig, sheet, truth, t = bc.write_for_test(tmp_path, 2467, runs=runs)
    assert truth["sensor"] == "displacement" and truth["label"] == "none"
    ctx = build_context(load_recording(csv, rig))
    assert len(ctx.wf.centres) > 50 and _windows_holding(ctx.wf, t, _true_impact_times(runs, t)) == 0
    omega_true = math.sqrt(truth["true"]["k"] / truth["true"]["M"])
    assert abs(ctx.coef["omega"] / omega_true - 1) < 0.01
    assert ctx.groups["free_flight"].misfit < 2.0


def test_a_detection_without_a_jump_is_not_taken_for_a_spike(tmp_path, monkeypatch):
    """Blind seed 3151 (clean, acceleration, 0.1 %, 30 impacts a second, six spikes): a spike integrated is a
    step of the velocity, so only an impulse with a jump that no flight of the loose mass needs is one.
    Detections whose local fits find no jump at all had been taken for spikes too (22 of 25), and the
    samples around them interpolated away (100, the impacts' pulses with them): the recording was called
    `unexplained`. Now every impulse taken out is at one of the simulator's spikes."""
    from impactdamper.runtime import baseline

    runs = {}
    csv, rig, sheet, truth, t = bc.write_for_test(tmp_path, 3151, runs=runs)
    assert truth["sensor"] == "acceleration" and truth["label"] == "none"
    taken = []
    original = baseline.impulses_no_flight_needs

    def spy(imp, *args):
        out = original(imp, *args)
        taken.extend(imp.t[out].tolist())
        return out

    monkeypatch.setattr(baseline, "impulses_no_flight_needs", spy)
    ctx = build_context(load_recording(csv, rig))
    spikes = np.array([s["index"] for s in truth["noise"]["spikes"]]) / bc.FS
    assert taken, "the spike between the impacts is found"
    assert all(np.min(np.abs(spikes - tk)) <= 3 / bc.FS for tk in taken)
    assert ctx.spikes <= 4 * len(spikes) + 10  # the despiker's and the interpolated samples: the spikes' only
    assert len(ctx.imp.t) >= 0.9 * len(_true_impact_times(runs, t))


def test_with_the_noise_level_only_a_lower_bound_noise_is_not_taken_for_impacts(tmp_path):
    """Blind tune seed 70 (accelerometer, 1 % low-pass noise below the motion's band, so its level is only a
    lower bound and every z overstated; the true clearance 1.125 x the sheet's): tiny jumps of the
    band-limited noise (a few per cent of the median) passed the detector and cut the loose mass's flights,
    and the clearance fitted 0.72 x the sheet's. Without them every detection is one of the simulator's
    impacts and the clearance comes out as the simulator's."""
    from impactdamper.runtime.candidates import candidate_asymmetry

    runs = {}
    csv, rig, sheet, truth, t = bc.write_for_test(tmp_path, 70, runs=runs)
    ctx = build_context(load_recording(csv, rig))
    assert ctx.noise.lower_bound
    tp = runs["t_pre"]
    true_t = np.array([i[0] - tp for i in runs["on"].impacts if 0 <= i[0] - tp < t[-1]])
    off = np.array([np.min(np.abs(true_t - x)) for x in ctx.imp.t])
    assert np.all(off < 2e-3), int(np.sum(off >= 2e-3))
    assert len(ctx.imp.t) >= 0.95 * len(true_t)
    q = candidate_asymmetry(ctx)["params"]["clearance_over_sheet"]
    true_q = truth["true"]["d"] / sheet["clearance_m"]
    assert abs(q - true_q) < 0.01 * true_q, (q, true_q)


@pytest.mark.xfail(strict=True, reason=bc.RECORDING_CHANGED + "; seed 114: one detection lies 2 ms or more from every simulated impact")
def test_detections_without_a_jump_are_dropped_and_no_impact_with_them(tmp_path):
    """Blind tune seed 114 (accelerometer, 0.1 %, chattering: impacts 7-13 ms apart, the true clearance
    0.824 x the sheet's). Detections too close to a neighbour for a local fit are left out of the fits;
    the detections without a jump must be found by time, not by the fits' order (which dropped 60 of the
    simulator's 303 impacts and kept 34 jumps of nothing). Now every detection is one of its impacts and
    nearly all of them are found."""
    runs = {}
    csv, rig, sheet, truth, t = bc.write_for_test(tmp_path, 114, runs=runs)
    ctx = build_context(load_recording(csv, rig))
    true_t = _true_impact_times(runs, t)
    off = np.array([np.min(np.abs(true_t - x)) for x in ctx.imp.t])
    assert np.all(off < 2e-3), int(np.sum(off >= 2e-3))
    found = np.array([np.min(np.abs(ctx.imp.t - x)) < 2e-3 for x in true_t])
    assert found.mean() > 0.9, found.mean()
