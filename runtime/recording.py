"""Recordings: NAME.csv (the signal) + NAME.json (the rig sheet), as docs/recording-format.md.

Everything here is SI, as the files are. `load_recording` validates both files and raises
InputError naming the file, the line or key, and what would be valid; suspicious but valid input
(millimetres labelled as metres, a sampling rate too low for the motion) is returned as warnings.
"""
from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .files import write_atomic
from .params import FRICTION, InputError
from .tables import UNIT_COLUMNS, read_table, to_si

TIME = "time_s"
DISPLACEMENT = "displacement_m"
ACCELERATION = "acceleration_m_per_s2"
MIN_SAMPLES = 64  # fewer cannot resolve a cycle and its derivatives
MAX_BYTES_SNIFF = 4096

RIG_KEYS = {
    "primary_mass_kg": "M, kg (> 0)",
    "spring_stiffness_N_per_m": "k, N/m (> 0)",
    "static_offset_m": "x0 = F(V0)/k, m (> 0)",
    "belt_speed_m_per_s": "V0, m/s (> 0)",
    "secondary_mass_kg": "m, kg (>= 0)",
    "clearance_m": "d, total free travel of the secondary, m (> 0)",
    "restitution": "chi (0 < chi <= 1)",
    "friction": '{"alpha": .., "beta": .., "gamma": ..}',
    "friction_tolerance": "relative uncertainty of the sheet's friction coefficients (> 0; default 0.1)",
    "source": "provenance and attribution (free text or object)",
    "fitted": '{"keys": [..], "by": ".."}: which keys were fitted, not measured (identify --write-rig)',
}


@dataclass
class RigSheet:
    """Nominal rig values (SI); None where the sheet does not give them."""

    primary_mass_kg: float
    spring_stiffness_N_per_m: float
    static_offset_m: float | None = None
    belt_speed_m_per_s: float | None = None
    secondary_mass_kg: float = 0.0
    clearance_m: float | None = None
    restitution: float | None = None
    friction: dict | None = None
    friction_tolerance: float = 0.1  # diagnose holds its fit of alpha, beta, gamma to the sheet's within this
    source: object = None
    fitted: dict | None = None

    @property
    def omega(self):
        return math.sqrt(self.spring_stiffness_N_per_m / self.primary_mass_kg)

    @property
    def has_damper(self):
        return self.secondary_mass_kg > 0

    def as_dict(self):
        return {k: getattr(self, k) for k in RIG_KEYS if getattr(self, k) is not None}


@dataclass
class Recording:
    time: np.ndarray  # s
    displacement: np.ndarray | None  # m
    acceleration: np.ndarray | None  # m/s^2
    rig: RigSheet | None
    path: str
    dropped_rows: list = field(default_factory=list)  # file line numbers dropped with drop_bad_rows
    warnings: list = field(default_factory=list)

    @property
    def fs(self):
        """Median sampling rate, Hz."""
        return 1.0 / float(np.median(np.diff(self.time)))


def _read_text(path: Path, what: str) -> str:
    if not path.exists():
        raise InputError(f"{path}: no such {what} file")
    if path.is_dir():
        raise InputError(f"{path}: is a folder, expected a {what} file")
    raw = path.read_bytes()
    if not raw.strip():
        raise InputError(f"{path}: the {what} file is empty")
    if b"\0" in raw[:MAX_BYTES_SNIFF]:
        raise InputError(f"{path}: looks binary (NUL bytes), expected a {what} text file"
                         + (" (a .mat file? convert it with `impactdamper convert colas2019`)" if what == "CSV" else ""))
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(f"{path}: not UTF-8 text at byte {exc.start}, expected a {what} text file") from None


def _positive(path, key, v, allow_zero=False):
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise InputError(f"{path}: {key} must be a number ({RIG_KEYS[key]}), got {json.dumps(v)}")
    if not math.isfinite(v) or (v < 0 if allow_zero else v <= 0):
        raise InputError(f"{path}: {key} must be {'>= 0' if allow_zero else '> 0'} ({RIG_KEYS[key]}), got {v}")
    return float(v)


def _nearest_key(key):
    import difflib

    near = difflib.get_close_matches(key, list(RIG_KEYS), n=1, cutoff=0.75)
    return near[0] if near else None


# a rig sheet length above this (m) is a bench-top rig's in millimetres more likely than in metres
SHEET_LENGTH_LIMIT_M = 0.5


def _length_warnings(path, vals) -> list:
    """Warnings for the sheet's lengths that look like millimetres labelled as metres: above
    SHEET_LENGTH_LIMIT_M, or a clearance of more than a hundred static offsets (the loose mass would then
    never reach a wall at the paper's amplitudes of a few x0)."""
    out = []
    for key in ("clearance_m", "static_offset_m"):
        v = vals.get(key)
        if v is not None and v > SHEET_LENGTH_LIMIT_M:
            out.append(f"{path}: {key} = {v:g} m: are these millimetres labelled as metres?")
    d, x0 = vals.get("clearance_m"), vals.get("static_offset_m")
    if d is not None and x0 and d > 100 * x0 and d <= SHEET_LENGTH_LIMIT_M:
        out.append(f"{path}: clearance_m = {d:g} m is {d / x0:.0f} x the static offset ({x0:g} m): the loose "
                   "mass would hardly reach a wall; millimetres labelled as metres?")
    return out


def load_rig(path) -> tuple[RigSheet, list]:
    """The rig sheet and warnings (unknown keys, lengths that look like millimetres)."""
    path = Path(path)
    text = _read_text(path, "rig sheet (JSON)")
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"{path}: invalid JSON at line {exc.lineno}, column {exc.colno}: {exc.msg}") from None
    if not isinstance(data, dict):
        raise InputError(f"{path}: the rig sheet must be a JSON object {{...}}, got {type(data).__name__}")
    unknown = [k for k in data if k not in RIG_KEYS]
    meant = {k: _nearest_key(k) for k in unknown}
    warnings = [f"{path}: unknown key {k!r} ignored (" + (f"did you mean {meant[k]!r}?" if meant[k] else
                                                          f"known: {', '.join(RIG_KEYS)}") + ")" for k in unknown]
    for key in ("primary_mass_kg", "spring_stiffness_N_per_m"):
        if key not in data:
            typo = [k for k in unknown if meant[k] == key]
            raise InputError(f"{path}: missing required key {key!r} ({RIG_KEYS[key]})"
                             + (f"; the sheet has {typo[0]!r}: a misspelling?" if typo else ""))
    vals = {k: _positive(path, k, data[k]) for k in ("primary_mass_kg", "spring_stiffness_N_per_m")}
    for key in ("static_offset_m", "belt_speed_m_per_s", "clearance_m"):
        if data.get(key) is not None:
            vals[key] = _positive(path, key, data[key])
    if data.get("secondary_mass_kg") is not None:
        vals["secondary_mass_kg"] = _positive(path, "secondary_mass_kg", data["secondary_mass_kg"], allow_zero=True)
    if data.get("restitution") is not None:
        chi = _positive(path, "restitution", data["restitution"])
        if chi > 1:
            raise InputError(f"{path}: restitution must satisfy 0 < chi <= 1, got {chi}")
        vals["restitution"] = chi
    if vals.get("secondary_mass_kg", 0) > 0:
        if "clearance_m" not in vals:
            raise InputError(f"{path}: a damper (secondary_mass_kg > 0) needs clearance_m ({RIG_KEYS['clearance_m']})")
        if "restitution" not in vals:
            raise InputError(f"{path}: a damper (secondary_mass_kg > 0) needs restitution ({RIG_KEYS['restitution']})")
    fr = data.get("friction")
    if fr is not None:
        if not isinstance(fr, dict):
            raise InputError(f"{path}: friction must be an object {RIG_KEYS['friction']}, got {json.dumps(fr)}")
        for k in FRICTION:
            if k not in fr:
                raise InputError(f"{path}: friction is missing {k!r} ({RIG_KEYS['friction']})")
            v = fr[k]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise InputError(f"{path}: friction.{k} must be a finite number, got {json.dumps(v)}")
        vals["friction"] = {k: float(fr[k]) for k in FRICTION}
    if data.get("friction_tolerance") is not None:
        vals["friction_tolerance"] = _positive(path, "friction_tolerance", data["friction_tolerance"])
        if fr is None:
            warnings.append(f"{path}: friction_tolerance ignored: the sheet gives no friction for it to qualify")
    warnings += _length_warnings(path, vals)
    vals["source"] = data.get("source")
    fitted = data.get("fitted")
    if fitted is not None:
        keys = fitted.get("keys") if isinstance(fitted, dict) else None
        if not (isinstance(keys, list) and all(isinstance(k, str) for k in keys)):
            raise InputError(f"{path}: fitted must be an object with a list of key names, {RIG_KEYS['fitted']}; "
                             f"got {json.dumps(fitted)[:80]}")
        vals["fitted"] = fitted
    return RigSheet(**vals), warnings


def _parse_table(path: Path, table, drop_bad_rows: bool):
    """Validated SI columns {time_s, displacement_m and/or acceleration_m_per_s2} and the dropped locations."""
    header, factors, notes = to_si(path, table.header)
    shown = ",".join(table.header)[:120]
    if TIME not in header:
        raise InputError(f"{path}: line 1: no '{TIME}' column (header: {shown}); "
                         f"expected {TIME} and {DISPLACEMENT} or {ACCELERATION} (or {', '.join(UNIT_COLUMNS)})")
    signal_cols = [c for c in (DISPLACEMENT, ACCELERATION) if c in header]
    if not signal_cols:
        raise InputError(f"{path}: line 1: needs a '{DISPLACEMENT}' or '{ACCELERATION}' column (header: {shown})")
    cols = [TIME] + signal_cols
    idx = [header.index(c) for c in cols]
    rows, dropped = [], []
    last_t = -math.inf
    try:
        for lineno, row in table.rows:
            if not row or all(isinstance(c, str) and not c.strip() for c in row):
                continue
            problem = None
            vals = []
            if len(row) < len(header):
                problem = f"{len(row)} fields, the header has {len(header)}"
            else:
                for c, i in zip(cols, idx):
                    cell = row[i].strip() if isinstance(row[i], str) else row[i]
                    try:
                        v = float(cell) * factors.get(c, 1.0)
                    except (ValueError, TypeError):
                        problem = f"column {table.header[i]}: {str(cell)[:30]!r} is not a number"
                        break
                    if not math.isfinite(v):
                        problem = f"column {table.header[i]}: {cell!r} (NaN and inf are not valid samples)"
                        break
                    vals.append(v)
            if problem is None and vals[0] <= last_t:
                problem = (f"{TIME} = {vals[0]!r} is a duplicate time stamp" if vals[0] == last_t else
                           f"{TIME} = {vals[0]!r} is not after the previous {last_t!r} (time must increase strictly)")
            if problem is not None:
                if not drop_bad_rows:
                    raise InputError(f"{path}: {table.where} {lineno}: {problem} "
                                     "(or pass --drop-bad-rows to skip such rows)")
                dropped.append(lineno)
                continue
            last_t = vals[0]
            rows.append(vals)
    except csv.Error as exc:
        raise InputError(f"{path}: not a readable CSV file: {exc}") from None
    if len(rows) < MIN_SAMPLES:
        raise InputError(f"{path}: {len(rows)} valid samples; at least {MIN_SAMPLES} are needed")
    data = np.array(rows)
    named = dict(zip(cols, data.T))
    return named, dropped, table.notes + notes


def load_recording(csv_path, rig_path=None, drop_bad_rows=False, need_rig=True) -> Recording:
    """Read and validate NAME.csv (or .npz, .parquet) and its rig sheet (default: NAME.json beside it)."""
    csv_path = Path(csv_path)
    table = read_table(csv_path, _read_text)
    named, dropped, warnings = _parse_table(csv_path, table, drop_bad_rows)
    if dropped:
        shown = ", ".join(map(str, dropped[:5])) + (", ..." if len(dropped) > 5 else "")
        warnings.append(f"{csv_path}: dropped {len(dropped)} bad row(s) at {table.where}(s) {shown}")
    rig = None
    if rig_path is None and need_rig:
        rig_path = csv_path.with_suffix(".json")
        if not rig_path.exists():
            raise InputError(f"{csv_path}: no rig sheet given and {rig_path.name} is not beside it (use --rig FILE.json)")
    if rig_path is not None:
        rig, w = load_rig(rig_path)
        warnings += w
    rec = Recording(named[TIME], named.get(DISPLACEMENT), named.get(ACCELERATION), rig, str(csv_path), dropped, warnings)
    rec.warnings += _suspicions(rec)
    return rec


def _suspicions(rec: Recording) -> list:
    out = []
    if rec.displacement is not None and np.ptp(rec.displacement) > 1.0:
        out.append(f"{rec.path}: the displacement spans {np.ptp(rec.displacement):.3g} m: are these millimetres "
                   f"labelled as metres? ({DISPLACEMENT} must be in m)")
    if rec.rig is not None:
        f_nat = rec.rig.omega / (2 * math.pi)
        if rec.fs < 20 * f_nat:
            out.append(f"{rec.path}: sampled at {rec.fs:.4g} Hz, under 20 samples per natural period "
                       f"({f_nat:.3g} Hz): impacts and derivatives will be poorly resolved")
    dt = np.diff(rec.time)
    if dt.max() > 1.5 * np.median(dt):
        out.append(f"{rec.path}: sampling is not uniform (largest step {dt.max():.3g} s, median {np.median(dt):.3g} s)")
    return out


def write_recording(stem, time, displacement, rig: dict):
    """NAME.csv + NAME.json, each written atomically (returns the two paths)."""
    stem = Path(stem)
    buf = io.StringIO()
    buf.write(f"{TIME},{DISPLACEMENT}\n")
    np.savetxt(buf, np.column_stack([time, displacement]), delimiter=",", fmt="%.9g")
    csv_path, json_path = stem.with_suffix(".csv"), stem.with_suffix(".json")
    write_atomic(csv_path, buf.getvalue())
    write_atomic(json_path, json.dumps(rig, indent=2) + "\n")
    return csv_path, json_path
