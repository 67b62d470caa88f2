"""identify -> rig sheet -> simulate: the model identified from a recording, written as a rig sheet and simulated
on that rig, beside what the recording measured (amplitude, frequency), all in SI."""
from __future__ import annotations

import math

import numpy as np

from .signal import despike, displacement_signal
from .params import DAMPER, FRICTION, InputError
from .recording import Recording


def fitted_sheet(rec: Recording, fit: dict, fit_omega=True, recording_name=None) -> dict:
    """The recording's rig sheet with the identified model in it (docs/recording-format.md, 'From identify').

    friction <- the weak-form alpha, beta, gamma; static_offset_m <- the fitted x0 (when the sheet had none);
    primary_mass_kg <- k / omega_fitted^2 when omega was fitted (the mass the measured natural frequency implies;
    the sheet's own is kept in fitted.sheet_primary_mass_kg). `fitted.keys` names what was fitted."""
    sheet = rec.rig.as_dict()
    sheet.pop("fitted", None)
    keys = ["friction"]
    sheet["friction"] = {"alpha": fit["alpha"], "beta": fit["beta"], "gamma": fit["gamma"]}
    if rec.rig.static_offset_m is None:
        sheet["static_offset_m"] = fit["x0_m"]
        keys.append("static_offset_m")
    fitted = {"keys": keys, "by": f"impactdamper identify {recording_name or rec.path} (weak form)"}
    if fit_omega:
        fitted["sheet_primary_mass_kg"] = rec.rig.primary_mass_kg
        sheet["primary_mass_kg"] = fit["effective_mass_kg"]
        keys.append("primary_mass_kg")
    sheet["fitted"] = fitted
    return sheet


def measured_motion(rec: Recording, omega: float) -> dict:
    """Amplitude (median over cycles of half the peak-to-peak, so a slow drift of the offset does not count) and
    frequency (the spectral peak between omega/2 and 2 omega, above the drift's low frequencies) over the whole
    recording (what identify fits), de-spiked as identify does. omega: the natural angular frequency, rad/s."""
    from .simulate import power_spectrum

    t, x, dt = displacement_signal(rec, "identify")
    x, _ = despike(x, rec.rig.omega, dt)
    f, p = power_spectrum(t - t[0], x - np.polyval(np.polyfit(t, x, 1), t))
    band = (f > omega / 2) & (f < 2 * omega)
    if not band.any():
        raise InputError(f"{rec.path}: the recording is too short to resolve its oscillation's frequency")
    i = int(np.flatnonzero(band)[np.argmax(p[band])])
    w = float(f[i])
    if 0 < i < len(p) - 1 and np.all(p[i - 1:i + 2] > 0):  # parabola through the log-power about the peak
        lm, l0, lp = np.log(p[i - 1:i + 2])
        if lm - 2 * l0 + lp < 0:
            w += 0.5 * (lm - lp) / (lm - 2 * l0 + lp) * (f[1] - f[0])
    amplitude, cycles = median_cycle_amplitude(x, 2 * math.pi / w / dt)
    return {"amplitude_m": amplitude, "frequency_Hz": float(w / (2 * math.pi)), "cycles": cycles,
            "amplitude_measure": AMPLITUDE_MEASURE}


AMPLITUDE_MEASURE = "median over cycles of half the peak-to-peak"


def median_cycle_amplitude(x, samples_per_cycle):
    """(median over consecutive cycles of half each one's peak-to-peak, number of cycles): the one amplitude
    measure of both the recording and the simulation, so that an irregular (impacting) motion, whose overall
    half peak-to-peak exceeds a typical cycle's, compares like with like."""
    n = max(int(round(samples_per_cycle)), 2)
    cycles = [0.5 * np.ptp(x[i:i + n]) for i in range(0, len(x) - n + 1, n)]
    return float(np.median(cycles)), len(cycles)


def simulated_motion(sheet_rig, periods=400) -> dict:
    """`simulate --rig SHEET` in SI: the steady state of the model the sheet describes (limit-cycle start)."""
    from .params import Params
    from .rigsetup import setup, si_scales, si_simulation
    from .simulate import simulate

    st = setup({k: None for k in FRICTION + DAMPER}, sheet_rig, "the fitted sheet")
    res = simulate(Params(**st.values), periods=periods, keep_series=True)
    r = res.as_dict()
    si = si_simulation(st.rig, r)
    # the recording's measure (median cycle), not simulate's half peak-to-peak of the whole window
    dtau = float(res.time[1] - res.time[0]) if res.time is not None and len(res.time) > 1 else float("nan")
    amplitude = (median_cycle_amplitude(res.x1, 2 * math.pi / r["Omega"] / dtau)[0] * si_scales(st.rig)["mm"] * 1e-3
                 if np.isfinite(dtau) and r["Omega"] > 0 else float("nan"))
    return {"amplitude_m": amplitude, "half_peak_to_peak_m": si["amplitude_mm"] * 1e-3,
            "frequency_Hz": si["frequency_Hz"], "status": r["status"], "impacts_per_s": si["impacts_per_s"],
            "amplitude_measure": AMPLITUDE_MEASURE}


def compare(rec: Recording, fit: dict, sheet: dict) -> dict:
    """Measured vs simulated amplitude and frequency of the identified model on the recording's rig."""
    from .recording import RigSheet

    rig = RigSheet(**sheet)
    meas, sim = measured_motion(rec, fit["omega_rad_per_s"]), simulated_motion(rig)
    return {"measured": meas, "simulated": sim,
            "amplitude_ratio": sim["amplitude_m"] / meas["amplitude_m"] if meas["amplitude_m"] > 0 else float("nan"),
            "frequency_ratio": sim["frequency_Hz"] / meas["frequency_Hz"]}
