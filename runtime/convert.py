"""Converters from published datasets to the recording format (docs/recording-format.md)."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from .params import InputError
from .recording import write_recording

G = 9.81  # m/s^2, as the dataset's normalisation Fnorm = spring force / (m g)
COLAS2019_MASS_KG = 30.7e-3
COLAS2019_SOURCE = {
    "dataset": "npusteln/stickslip (N. Pustelnik, V. Vidal, ENS de Lyon)",
    "reference": "J. Colas, N. Pustelnik, C. Oliver, P. Abry, J.-C. Geminard, V. Vidal, 'Nonlinear denoising for "
                 "solid friction dynamics characterization', Physical Review E (2019)",
    "licence": "CeCILL-B (BSD-like, attribution required); see LICENCE-CeCILL-B.txt of the dataset",
    "measurement": "paper sliding on paper; slider of mass 30.7 g pulled through a spring whose far end is driven at "
                   "constant speed; in the drive's frame the mass-on-a-moving-belt oscillator",
}
_NAME = re.compile(r"k(?P<k>\d+(?:\.\d+)?)Nm_v(?P<v>\d+(?:\.\d+)?)")


def colas2019(mat_path, out_dir) -> tuple[Path, Path]:
    """k168Nm_v4300.mat -> OUT/k168Nm_v4300.csv + .json: X = spring extension = Fnorm m g / k."""
    from scipy.io import loadmat

    mat_path = Path(mat_path)
    if not mat_path.exists():  # first: a missing file is the likelier mistake than its name's format
        raise InputError(f"{mat_path}: no such file")
    m = _NAME.search(mat_path.stem)
    if not m:
        raise InputError(f"{mat_path}: the file name must carry k and V as in k168Nm_v4300.mat (k in N/m, V in um/s)")
    k, V = float(m["k"]), float(m["v"]) * 1e-6
    try:
        data = loadmat(mat_path)
    except Exception as exc:  # scipy raises several types for a file that is not MATLAB
        raise InputError(f"{mat_path}: not a readable MATLAB file ({type(exc).__name__}: {exc})") from None
    for key in ("t", "Fnorm"):
        if key not in data:
            raise InputError(f"{mat_path}: no variable {key!r} (found: {', '.join(k for k in data if not k.startswith('__'))})")
    t, F = np.ravel(data["t"]).astype(float), np.ravel(data["Fnorm"]).astype(float)
    if len(t) != len(F):
        raise InputError(f"{mat_path}: t has {len(t)} samples, Fnorm {len(F)}")
    X = F * COLAS2019_MASS_KG * G / k
    rig = {"primary_mass_kg": COLAS2019_MASS_KG, "spring_stiffness_N_per_m": k, "belt_speed_m_per_s": V,
           "secondary_mass_kg": 0.0,
           "source": dict(COLAS2019_SOURCE, original_file=mat_path.name,
                          conversion="displacement_m = Fnorm * m * g / k with m = 30.7 g, g = 9.81 m/s^2, "
                                     "k and V from the file name")}
    return write_recording(Path(out_dir) / mat_path.stem, t, X, rig)
