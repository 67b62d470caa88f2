"""--rig on the computing commands: parameters from the rig sheet, output paths checked before the run, and SI
values beside the non-dimensional ones (the physics of the conversion is runtime/rigsetup.py)."""
from __future__ import annotations

import math
import sys

from ..runtime.params import InputError


def warn(warnings):
    for w in warnings:
        print(f"warning: {w}", file=sys.stderr)


def check_outputs(args):
    """Output files named on the command line, checked before any work (folders named by --out, --plots are made)."""
    from ..runtime.files import check_output_file

    if getattr(args, "json", None) not in (None, "-"):
        check_output_file(args.json, "--json")
    for attr, option in (("plot", "--plot"), ("write_rig", "--write-rig"), ("write_recording", "--write-recording")):
        if getattr(args, attr, None):
            check_output_file(getattr(args, attr), option)
    if args.command == "sweep":
        check_output_file(args.out, "--out")


def apply_rig(args):
    """Fill the parameters not given on the command line from the rig sheet (or the paper's defaults), and keep
    where each came from and the SI rig in args.setup."""
    from ..runtime.params import DAMPER, FRICTION
    from ..runtime.rigsetup import COMMAND_LINE, setup

    kind = getattr(args, "rig_params", None)
    if kind is None:
        return
    sheet = None
    if args.rig:
        from ..runtime.recording import load_rig

        sheet, warnings = load_rig(args.rig)
        warn(warnings)
        args.sheet_warnings = warnings  # and in --json (with_si)
    names = FRICTION + (DAMPER if kind != "friction" else ())
    given = {k: getattr(args, k) for k in names}
    if kind == "ranges":  # the sweep's ranges are text: the sheet fills only those not given
        ranges = {k: given.pop(k) for k in DAMPER}
        given.update({k: None for k in DAMPER})
    args.setup = setup(given, sheet, args.rig, damper=kind != "friction")
    args.belt_speed_m_per_s = getattr(sheet, "belt_speed_m_per_s", None)  # with_si checks the motion against it
    for k in names:
        if kind == "ranges" and k in DAMPER and ranges[k] is not None:
            args.setup.values.pop(k, None)
            args.setup.origin[k] = COMMAND_LINE
            continue
        if k not in args.setup.values:
            raise InputError(f"--{k} is required (or a rig sheet with a damper: --rig RIG.json with secondary_mass_kg, "
                             "clearance_m, restitution)")
        setattr(args, k, repr(args.setup.values[k]) if kind == "ranges" and k in DAMPER else args.setup.values[k])


def with_si(args, data, human, si):
    """The SI values (si: dict with unit-suffixed keys) beside the non-dimensional ones, and which rig."""
    st = args.setup
    data["rig_setup"] = st.as_dict()
    if getattr(args, "sheet_warnings", None):
        data.setdefault("warnings", []).extend(args.sheet_warnings)
    if st.rig is None:
        return data, human + "\n" + st.describe()
    data["si"] = si
    sticks = beyond_belt_speed(si, getattr(args, "belt_speed_m_per_s", None))
    if sticks:
        warn([sticks])
        data.setdefault("warnings", []).append(sticks)
    shown = [_si_text(k, v) for k, v in si.items() if isinstance(v, float) and math.isfinite(v)]
    lines = ["; ".join(shown[i:i + 4]) for i in range(0, len(shown), 4)]
    return data, human + "\n" + st.describe() + ("\nin SI: " + "\n       ".join(lines) if lines else "")


def beyond_belt_speed(si, belt):
    """A warning when the primary's velocity amplitude reaches the sheet's belt speed (the slider would then
    stick on the belt, which eq. (6)'s smooth friction law leaves out), else None."""
    if not belt or not si:
        return None
    v = si.get("velocity_amplitude_m_per_s")
    if v is None and si.get("amplitude_mm") is not None and si.get("frequency_Hz"):
        v = si["amplitude_mm"] * 1e-3 * 2 * math.pi * si["frequency_Hz"]  # harmonic estimate
    if v is None or not math.isfinite(v) or v < abs(belt):
        return None
    return (f"the primary's velocity amplitude {v:.3g} m/s reaches the belt speed {abs(belt):.3g} m/s from the rig "
            "sheet: the slider would stick on the belt, which the smooth friction law of eq. (6) does not model "
            "(diagnose's stick_slip candidate does)")


_UNITS = (("_m_per_s", "m/s"), ("_N_s", "N s"), ("_per_s", "per s"), ("_mm", "mm"), ("_Hz", "Hz"), ("_N", "N"), ("_s", "s"))


def _si_text(key, v):
    """amplitude_mm, 20.92 -> 'amplitude 20.92 mm' (the key's suffix is its unit)."""
    for suffix, unit in _UNITS:
        if key.endswith(suffix):
            return f"{key[:-len(suffix)].replace('_', ' ')} {v:.5g} {unit}"
    return f"{key.replace('_', ' ')} {v:.5g}"
