"""The rig a computing command runs on: non-dimensional parameters from a rig sheet (or the command line) and
the SI scales to report results in, every value labelled with where it came from.

SI in (the rig sheet, docs/recording-format.md), non-dimensional inside (Params), SI out beside the
non-dimensional values: lengths in units of x0, time in 1/omega with omega = sqrt(k/M), velocity in x0 omega.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from .params import DAMPER, FRICTION, PAPER_ALPHA, PAPER_BETA, PAPER_GAMMA, PAPER_RIG, InputError, Rig

SHEET = "from the rig sheet"
FITTED = "fitted"
COMMAND_LINE = "from the command line"
PAPER = "the paper's eq. (12)"
PAPER_RIG_NAME = "the paper's rig (section 4: M = 0.56 kg, k = 763 N/m, x0 = 10 mm)"
NO_DAMPER = "unused: no damper (rm = 0)"
# without a damper the walls are put this far away (in x0) that they are never reached: d0 and chi then play no part
UNREACHED_D0, UNUSED_CHI = 1.0e3, 1.0


@dataclass
class Setup:
    """Where the parameters of one run come from, and the SI scales of its rig (None: non-dimensional only)."""

    values: dict  # alpha, beta, gamma, d0, rm, chi -> float (those known)
    origin: dict  # the same keys -> SHEET, FITTED, COMMAND_LINE, PAPER, NO_DAMPER
    rig: Rig | None = None
    rig_name: str = "none: non-dimensional results only (give --rig RIG.json for SI values)"
    sheet_si: dict = field(default_factory=dict)  # SI values read from the sheet: key -> (value, origin)

    def describe(self) -> str:
        """One or two lines: which rig, and where each parameter came from."""
        if self.rig is None:
            return f"rig: {self.rig_name}"
        si = "; ".join(f"{k} = {v:.6g} ({o})" for k, (v, o) in self.sheet_si.items())
        par = ", ".join(f"{k} = {self.values[k]:.6g} ({self.origin[k]})" for k in FRICTION + DAMPER if k in self.values)
        return (f"rig: {self.rig_name}" + (f": {si}" if si else "")
                + f" (natural frequency sqrt(k/M)/2pi = {self.rig.omega / (2 * math.pi):.4g} Hz)\nparameters: {par}")

    def as_dict(self) -> dict:
        d = {"rig": self.rig_name, "parameters": {k: {"value": v, "origin": self.origin[k]} for k, v in self.values.items()}}
        if self.rig is not None:
            d["scales"] = {"M_kg": self.rig.M, "k_N_per_m": self.rig.k, "x0_m": self.rig.x0,
                           "omega_rad_per_s": self.rig.omega, "natural_frequency_Hz": self.rig.omega / (2 * math.pi)}
            d["sheet"] = {k: {"value": v, "origin": o} for k, (v, o) in self.sheet_si.items()}
        return d


def _origin_of(sheet, key):
    fitted = (sheet.fitted or {}).get("keys", []) if isinstance(sheet.fitted, dict) else []
    return FITTED if key in fitted else SHEET


def setup(given: dict, sheet=None, sheet_path=None, damper=True) -> Setup:
    """given: alpha, beta, gamma, d0, rm, chi from the command line (None where not given). With a sheet
    (a RigSheet) the missing ones come from it; without, friction is the paper's eq. (12), and the paper's
    rig is the SI rig only when nothing but the damper was given (the paper's friction is the paper's rig's)."""
    values, origin = {}, {}
    for k, v in given.items():
        if v is not None:
            values[k], origin[k] = v, COMMAND_LINE
    if sheet is None:
        for k, v in zip(FRICTION, (PAPER_ALPHA, PAPER_BETA, PAPER_GAMMA)):
            if k not in values:
                values[k], origin[k] = v, PAPER
        if all(origin[k] == PAPER for k in FRICTION):
            return Setup(values, origin, PAPER_RIG, PAPER_RIG_NAME)
        return Setup(values, origin)
    if sheet.static_offset_m is None:
        raise InputError(f"{sheet_path}: --rig needs static_offset_m (x0, m) on the rig sheet to convert lengths "
                         "(`impactdamper identify REC.csv --write-rig OUT.json` fits it from a recording)")
    rig = Rig(sheet.primary_mass_kg, sheet.spring_stiffness_N_per_m, sheet.static_offset_m)
    si = {"primary_mass_kg": (sheet.primary_mass_kg, _origin_of(sheet, "primary_mass_kg")),
          "spring_stiffness_N_per_m": (sheet.spring_stiffness_N_per_m, _origin_of(sheet, "spring_stiffness_N_per_m")),
          "static_offset_m": (sheet.static_offset_m, _origin_of(sheet, "static_offset_m"))}
    if sheet.friction:
        for k in FRICTION:
            if k not in values:
                values[k], origin[k] = sheet.friction[k], _origin_of(sheet, "friction")
    else:
        for k, v in zip(FRICTION, (PAPER_ALPHA, PAPER_BETA, PAPER_GAMMA)):
            if k not in values:
                values[k], origin[k] = v, PAPER + ", the rig sheet having no friction"
    # each damper parameter's sheet key, and the SI value per unit of it: rm = m / M, d0 = d / (2 x0), chi
    sheet_key = {"rm": "secondary_mass_kg", "d0": "clearance_m", "chi": "restitution"}
    per_unit = {"rm": sheet.primary_mass_kg, "d0": 2 * sheet.static_offset_m, "chi": 1.0}
    if damper:
        if sheet.has_damper:
            for k, key in sheet_key.items():
                si[key] = (getattr(sheet, key), _origin_of(sheet, key))
                if k not in values:
                    values[k], origin[k] = getattr(sheet, key) / per_unit[k], _origin_of(sheet, key)
        else:
            if "rm" not in values:
                values["rm"], origin["rm"] = 0.0, "from the rig sheet: no secondary mass"
            for k, v in (("d0", UNREACHED_D0), ("chi", UNUSED_CHI)):
                if k not in values:
                    values[k], origin[k] = v, NO_DAMPER
        # a damper parameter the command line gave replaces the sheet's: say so in SI, the sheet's value beside it
        for k, key in sheet_key.items():
            if origin.get(k) == COMMAND_LINE and isinstance(values[k], (int, float)):
                old = getattr(sheet, key) if sheet.has_damper else None
                si[key] = (values[k] * per_unit[k], f"{COMMAND_LINE} (--{k})"
                           + (f"; the rig sheet's {old:.6g}" if old is not None else ""))
    return Setup(values, origin, rig, f"the rig sheet {sheet_path}", si)


# --- SI results beside the non-dimensional ones ------------------------------------------------------------------
def si_scales(rig: Rig) -> dict:
    return {"mm": rig.x0 * 1e3, "Hz": rig.omega / (2 * math.pi), "m_per_s": rig.x0 * rig.omega, "s": 1 / rig.omega,
            "N": rig.k * rig.x0}


def si_limit_cycle(rig: Rig, lc: dict) -> dict:
    s = si_scales(rig)
    return {"A1_mm": lc["A1"] * s["mm"], "peak_to_peak_mm": lc["peak_to_peak"] * s["mm"],
            "mean_shift_mm": lc["mean_shift"] * s["mm"], "frequency_Hz": s["Hz"],
            "velocity_amplitude_m_per_s": lc["A1"] * s["m_per_s"], "spring_force_amplitude_N": lc["A1"] * s["N"]}


def si_solution(rig: Rig, sol: dict, rm: float) -> dict:
    """The two-impact solution: amplitude, frequency, the secondary's velocities after its impacts, the
    impulse each impact gives the primary (momentum of the secondary changed by m (v2 - v1))."""
    s = si_scales(rig)
    f = sol["Omega"] * s["Hz"]
    m = rm * rig.M
    return {"amplitude_mm": sol["a"] * s["mm"], "frequency_Hz": f, "period_s": 1 / f if f > 0 else float("nan"),
            "tau1_s": sol["tau1"] * s["s"], "secondary_velocity_after_right_impact_m_per_s": sol["v1"] * s["m_per_s"],
            "secondary_velocity_after_left_impact_m_per_s": sol["v2"] * s["m_per_s"],
            "impulse_per_impact_N_s": m * abs(sol["v2"] - sol["v1"]) * s["m_per_s"], "impacts_per_s": 2 * f,
            "spring_force_amplitude_N": sol["a"] * s["N"]}


def si_simulation(rig: Rig, r: dict) -> dict:
    s = si_scales(rig)
    f = r["Omega"] * s["Hz"]
    out = {"amplitude_mm": r["amplitude"] * s["mm"], "peak_to_peak_mm": 2 * r["amplitude"] * s["mm"],
           "a1_mm": r["a1"] * s["mm"], "mean_mm": r["mean"] * s["mm"], "frequency_Hz": f,
           "impacts_per_s": r["impacts_per_cycle"] * f, "spring_force_amplitude_N": r["amplitude"] * s["N"]}
    if r.get("impact_speed_max") is not None:  # relative speed of the secondary at its hardest impact
        out["impact_speed_max_m_per_s"] = r["impact_speed_max"] * s["m_per_s"]
    return out


def si_orbit(rig: Rig, o: dict) -> dict:
    s = si_scales(rig)
    f = o["Omega"] * s["Hz"] if o.get("Omega") is not None else float("nan")
    return {"a1_mm": o["a1"] * s["mm"] if o.get("a1") is not None else float("nan"), "frequency_Hz": f,
            "tau1_s": o["tau1"] * s["s"] if o.get("tau1") is not None else float("nan"),
            "impacts_per_s": len(o.get("pattern") or "") * f}
