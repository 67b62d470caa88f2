"""Reading a recording's table: CSV in its common dialects, .npz and .parquet, and unit-suffixed columns.

Only the reading lives here; what a valid recording is (columns, finite samples, increasing time) is
`recording.py`'s job. Everything forgiven is said: each call returns notes that become warnings.
"""
from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .params import InputError

STANDARD_GRAVITY = 9.80665  # m/s^2, what an accelerometer's "g" means (ISO 80000-3)

# column name -> (SI column, factor to SI)
UNIT_COLUMNS = {
    "time_ms": ("time_s", 1e-3),
    "time_us": ("time_s", 1e-6),
    "displacement_mm": ("displacement_m", 1e-3),
    "displacement_um": ("displacement_m", 1e-6),
    "displacement_nm": ("displacement_m", 1e-9),
    "acceleration_g": ("acceleration_m_per_s2", STANDARD_GRAVITY),
    "acceleration_mm_per_s2": ("acceleration_m_per_s2", 1e-3),
}
DELIMITERS = {",": "comma", ";": "semicolon", "\t": "tab"}


@dataclass
class Table:
    header: list  # column names as in the file
    rows: object  # iterable of (location number, list of cells: str or float)
    where: str = "line"  # what the location number counts: file lines, or rows of a binary table
    notes: list = field(default_factory=list)


def _csv_table(path: Path, text: str) -> Table:
    lines = text.splitlines()
    content = [(i + 1, ln) for i, ln in enumerate(lines) if ln.strip() and not ln.lstrip().startswith("#")]
    notes = []
    n_comments = sum(1 for ln in lines if ln.lstrip().startswith("#"))
    if n_comments:
        notes.append(f"{path}: skipped {n_comments} comment line(s) starting with '#'")
    if not content:
        raise InputError(f"{path}: no header line (the file holds only comments or blank lines)")
    head_no, head = content[0]
    delim = next((d for d in DELIMITERS if d in head), None)
    if delim is None and len(head.split()) > 1:
        notes.append(f"{path}: columns separated by spaces (no comma in the header line {head_no})")
    elif delim not in (None, ","):
        notes.append(f"{path}: columns separated by {DELIMITERS[delim]}s, not commas")

    def split(line):
        if delim is None:
            return line.split()
        try:
            return next(csv.reader([line], delimiter=delim))
        except (csv.Error, StopIteration) as exc:
            raise InputError(f"{path}: not a readable CSV file: {exc}") from None

    header = [h.strip() for h in split(head)]
    rows = ((no, split(ln)) for no, ln in content[1:])
    if delim == ";":  # a semicolon file may write decimals with commas (0,25): read them as points, and say so
        rows = _decimal_commas(path, rows, notes)
    return Table(header, rows, "line", notes)


def _decimal_commas(path, rows, notes):
    said = False
    for no, cells in rows:
        fixed = [c.replace(",", ".") if "," in c and "." not in c else c for c in cells]
        if fixed != cells and not said:
            notes.append(f"{path}: decimal commas read as points (from line {no})")
            said = True
        yield no, fixed


def _array_table(path: Path, columns: dict, kind: str) -> Table:
    """Named 1-D numeric arrays of one length -> a table with row numbers (1-based)."""
    arrays = {}
    for name, a in columns.items():
        a = np.asarray(a)
        if a.ndim != 1:
            raise InputError(f"{path}: {kind} column {name!r} has shape {a.shape}; columns must be 1-D")
        if not (np.issubdtype(a.dtype, np.number) or a.dtype == object):
            raise InputError(f"{path}: {kind} column {name!r} holds {a.dtype}, not numbers")
        arrays[name] = a
    lengths = {len(a) for a in arrays.values()}
    if len(lengths) > 1:
        raise InputError(f"{path}: {kind} columns of different lengths ({', '.join(f'{k}: {len(v)}' for k, v in arrays.items())})")
    header = list(arrays)
    n = lengths.pop() if lengths else 0
    cols = [arrays[h].tolist() for h in header]
    rows = ((i + 1, [("nan" if c[i] is None else c[i]) for c in cols]) for i in range(n))
    return Table(header, rows, "row", [])


def _npz_table(path: Path) -> Table:
    try:
        with np.load(path, allow_pickle=False) as z:
            columns = {k: z[k] for k in z.files}
    except Exception as exc:  # zipfile, pickle and format errors come in several types
        raise InputError(f"{path}: not a readable .npz file ({type(exc).__name__}: {exc})") from None
    return _array_table(path, columns, ".npz")


def _parquet_table(path: Path) -> Table:
    try:
        import pyarrow.parquet as pq
    except ImportError:
        raise InputError(f"{path}: reading .parquet needs pyarrow, an optional extra: "
                         "pip install 'impactdamper[parquet]' (or save the recording as .csv or .npz)") from None
    try:
        t = pq.read_table(path)
        columns = {name: t.column(name).to_numpy(zero_copy_only=False) for name in t.column_names}
    except Exception as exc:  # pyarrow raises its own error types for a file that is not parquet
        raise InputError(f"{path}: not a readable .parquet file ({type(exc).__name__}: {exc})") from None
    return _array_table(path, columns, ".parquet")


def read_table(path: Path, read_text) -> Table:
    """The table in `path`, by its suffix: .npz, .parquet, else text (CSV and its dialects)."""
    suffix = path.suffix.lower()
    if suffix in (".npz", ".parquet"):
        if not path.exists():
            raise InputError(f"{path}: no such recording file")
        if path.is_dir():
            raise InputError(f"{path}: is a folder, expected a recording file")
        return _npz_table(path) if suffix == ".npz" else _parquet_table(path)
    return _csv_table(path, read_text(path, "CSV"))


def to_si(path: Path, header: list) -> tuple[list, dict, list]:
    """Header with unit-suffixed names replaced by their SI names (when the SI column is not there too),
    the factor for each SI name, and notes saying what was converted."""
    names, factors, notes = list(header), {}, []
    for i, h in enumerate(header):
        if h in UNIT_COLUMNS:
            si, factor = UNIT_COLUMNS[h]
            if si in names:
                notes.append(f"{path}: column {h!r} ignored: {si!r} is there too")
                continue
            names[i], factors[si] = si, factor
            notes.append(f"{path}: column {h!r} converted to {si} (x {factor:g})")
    return names, factors, notes

