"""The free-flight residual's noise (baseline._free_flight_sigma) is measured on the fit the misfit is measured
on, the rig sheet's friction prior included: checked on one blind recording against the same simulated
motion with another draw of its noise (tests/blind_catalogue.py's own simulation, noise added here)."""
import json

import numpy as np

import blind_catalogue as bc

from impactdamper.runtime.baseline import build_context
from impactdamper.runtime.recording import load_recording


def test_the_free_flight_noise_does_not_depend_on_the_noise_draw(tmp_path):
    """Spent held-out seed 6723 (0.3 % white noise, the paper's rig, 22 impacts a second: 84 free-flight
    windows between them). Its noise's imprint on the free-flight residual had been measured on refits
    without the sheet's friction prior, whose friction (ill-conditioned on such short flights: alpha -0.88
    where the sheet says -0.056) took up part of each fresh realization: 1.6e-4 m here, 2.7e-4 m on the same
    motion with another white draw of the same sigma, so the recording's flights misfit 1.46 x noise and a
    friction law beyond the cubic was named (a false alarm: the simulator's effect is a restitution curve).
    Measured with the prior, the two agree, and both misfit about as the noise does."""
    runs = {}
    csv, rig, sheet, truth, t = bc.write_for_test(tmp_path, 6723, runs=runs)
    n = len(t)
    clean, _ = bc.clean_signals(runs["on"], n)
    other = clean + truth["noise"]["sigma"] * np.random.default_rng(5).standard_normal(n)
    redrawn = tmp_path / "redrawn.csv"
    np.savetxt(redrawn, np.column_stack([t, other]), delimiter=",", header="time_s,displacement_m", comments="",
               fmt="%.9e")
    ctx = {name: build_context(load_recording(p, rig)) for name, p in (("recording", csv), ("redrawn", redrawn))}
    sigma = {k: float(np.median(c.wf.sigma_noise)) for k, c in ctx.items()}
    assert abs(np.log(sigma["recording"] / sigma["redrawn"])) < np.log(1.25), sigma
    for c in ctx.values():
        assert c.groups["free_flight"].misfit < 1.25, c.groups["free_flight"].misfit
    assert json.loads(rig.read_text())["friction"]  # the premise: a sheet with the friction, so a prior
