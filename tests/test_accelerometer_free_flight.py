"""An accelerometer on a rig with a damper, 3-4 impacts a period (a blind-catalogue recording: the
test-only simulator, AR(1) noise of 0.3 % of the amplitude, drift, spikes, 12-bit quantization).

Between impacts the primary flies freely; fitted across impacts, their momentum passes for inertia
and the natural frequency comes out low by about sqrt(1 + rm) (5 % here). The free-flight fit must
keep every true impact out of its windows and find omega = sqrt(k / M) of the simulator's truth."""
import json
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import blind_catalogue as bc  # noqa: E402

from impactdamper.runtime.baseline import build_context  # noqa: E402
from impactdamper.runtime.recording import load_recording  # noqa: E402

SEED = 38  # a tune-half seed: clean, acceleration, AR(1) noise, quantized


def test_free_flight_windows_hold_no_impact_and_omega_is_the_rigs(tmp_path):
    runs = {}
    sheet, truth, t, col, signal = bc.generate(SEED, runs=runs)
    assert truth["sensor"] == "acceleration" and truth["label"] == "none"
    csv, rig = tmp_path / "r.csv", tmp_path / "r.json"
    np.savetxt(csv, np.column_stack([t, signal]), delimiter=",", header=f"time_s,{col}", comments="", fmt="%.10e")
    rig.write_text(json.dumps(sheet))
    ctx = build_context(load_recording(csv, rig))
    t_imp = np.array([i[0] for i in runs["on"].impacts]) - runs["t_pre"]
    t_imp = t_imp[(t_imp >= 0) & (t_imp < t[-1])]
    period = 2 * math.pi / math.sqrt(truth["true"]["k"] / truth["true"]["M"])
    assert len(t_imp) > 3 * t[-1] / period  # dense impacts: the case that tempted the fallback
    wf = ctx.wf
    lo, hi = t[wf.centres - wf.half], t[wf.centres + wf.half]
    j = np.searchsorted(t_imp, lo)
    holds = (j < len(t_imp)) & (t_imp[np.minimum(j, len(t_imp) - 1)] <= hi)
    assert len(wf.centres) > 50
    assert holds.sum() == 0
    omega_true = math.sqrt(truth["true"]["k"] / truth["true"]["M"])
    assert abs(ctx.coef["omega"] / omega_true - 1) < 0.01
