"""A simulated recording in the recording format (docs/recording-format.md): the event-driven simulator's
steady motion on a rig, sampled in SI (time_s, displacement_m), with optional white sensor noise, and the
rig sheet that describes it beside it. What `diagnose` and `identify` read, so a rig can be tried end to end
before it is built. Non-dimensional inside (the simulator), SI in the files."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from .files import write_atomic
from .params import InputError, Params, Rig


DEFAULT_NOISE = 1e-3  # of the motion's half peak-to-peak: the blind catalogue's lowest level, a good displacement sensor


def simulated_recording(params: Params, rig: Rig, sampling_Hz=2000.0, seconds=20.0, noise_m=None, seed=0,
                        start="limit-cycle", transient_periods=400.0):
    """(time_s, displacement_m, status, noise_m): `transient_periods` natural periods from `start` (as
    `simulate`), then `seconds` of the motion sampled at `sampling_Hz`; X = x0 (1 + x1), plus N(0, noise_m^2)
    per sample (noise_m None: DEFAULT_NOISE of the motion's half peak-to-peak; 0: none. `diagnose` measures
    misfits in units of the noise, and a noise-free recording's only noise is the simulator's integration
    error, which the paper's model then misfits by many times)."""
    from . import integrator as ig
    from .simulate import simulate
    from .simulation_check import integrate_model

    if not (sampling_Hz > 0 and seconds > 0 and (noise_m is None or noise_m >= 0)):
        raise InputError(f"need sampling_Hz > 0, seconds > 0 and noise_m >= 0; got {sampling_Hz}, {seconds}, {noise_m}")
    n = int(round(seconds * sampling_Hz)) + 1
    dtau = rig.omega / sampling_Hz
    if dtau > 2 * math.pi / 8:
        raise InputError(f"--sampling-Hz {sampling_Hz:g} gives fewer than 8 samples per natural period "
                         f"({rig.omega / (2 * math.pi):.4g} Hz): too coarse for a recording")
    r = simulate(params, start=start, periods=transient_periods)
    if r.status != "ok" or r.final is None:
        raise InputError(f"the transient did not end in a steady motion to record: {r.status}")
    y = np.asarray(r.final[0], float)
    damper = (params.d0, params.rm, params.chi) if params.rm > 0 else None
    periods = (n - 1) * dtau / (2 * math.pi)
    out = integrate_model(y, n, dtau, params.alpha, params.beta, params.gamma, damper, int(50 * periods + 1000))
    status = ig.STATUS_TEXT[int(out[8])]
    x1 = out[0][:, 0]
    if status != "ok" or not np.all(np.isfinite(x1)):
        raise InputError(f"the recorded span did not complete: {status}")
    t = np.arange(n) / sampling_Hz
    X = rig.x0 * (1.0 + x1)
    if noise_m is None:
        noise_m = DEFAULT_NOISE * 0.5 * float(np.ptp(X))
    if noise_m > 0:
        X = X + np.random.default_rng(seed).normal(0.0, noise_m, n)
    return t, X, status, float(noise_m)


def rig_sheet_of(params: Params, rig: Rig, belt_speed_m_per_s=None, provenance=None) -> dict:
    """The rig sheet of the simulated rig: the model's values in SI (clearance d = 2 d0 x0, m = rm M)."""
    sheet = {"primary_mass_kg": rig.M, "spring_stiffness_N_per_m": rig.k, "static_offset_m": rig.x0,
             "friction": {"alpha": params.alpha, "beta": params.beta, "gamma": params.gamma}}
    if belt_speed_m_per_s:
        sheet["belt_speed_m_per_s"] = belt_speed_m_per_s
    if params.rm > 0:
        sheet.update(secondary_mass_kg=params.rm * rig.M, clearance_m=2 * params.d0 * rig.x0, restitution=params.chi)
    if provenance:
        sheet["source"] = provenance
    return sheet


def write_recording(csv_path, t, X, sheet: dict):
    """NAME.csv (time_s, displacement_m) and NAME.json (the rig sheet) beside it; returns both paths."""
    csv_path = Path(csv_path)
    if csv_path.suffix.lower() != ".csv":
        raise InputError(f"--write-recording needs a .csv name (the rig sheet goes beside it as .json), got {csv_path}")
    body = "time_s,displacement_m\n" + "\n".join(f"{a:.12g},{b:.12g}" for a, b in zip(t, X)) + "\n"
    write_atomic(csv_path, body)
    json_path = csv_path.with_suffix(".json")
    write_atomic(json_path, json.dumps(sheet, indent=2) + "\n")
    return csv_path, json_path
