"""Evaluated designs kept on disk, so an interrupted design study resumes where it stopped.

One JSON line per design, appended (and flushed) as each batch finishes: a kill loses at most
the batch in progress. Each line carries a fingerprint of everything that determines the result
(problem, samples, phase), and only lines with the current fingerprint are reused."""
from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from pathlib import Path

import numpy as np

FILE = "evaluations.jsonl"


def _fingerprint(problem, samples, phase):
    p = dataclasses.asdict(problem)
    p["rig"] = dataclasses.asdict(problem.rig)
    blob = json.dumps(dict(problem=p, chi_z=samples.chi_z.tolist(), scale=samples.friction_scale.tolist(),
                           start=samples.start, phase=phase), sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _num(v):
    return None if not np.isfinite(v) else float(v)


class Store:
    def __init__(self, folder, problem, samples, phase):
        self.path = Path(folder) / FILE
        self.fp = _fingerprint(problem, samples, phase)
        self.phase = phase
        self.held = {}
        self.other_settings = 0  # lines of studies with other settings (kept in the file, not reused)
        if self.path.exists():
            for line in self.path.read_text().splitlines():
                try:
                    d = json.loads(line)
                except json.JSONDecodeError:  # a line cut by a kill
                    continue
                if d.get("fingerprint") == self.fp:
                    self.held[(d["material"], d["rm"], d["d0"])] = d
                elif d.get("phase") == phase:
                    self.other_settings += 1

    def get(self, design):
        from .design import Evaluation

        d = self.held.get(design.key)
        if d is None:
            return None
        f = lambda k: np.array([np.nan if v is None else v for v in d[k]], float)  # noqa: E731
        return Evaluation(design, f("amplitude"), f("impact_speed"), f("impacts_per_tau"), f("chi"), d["start"],
                          d["status"])

    def put(self, e):
        material, rm, d0 = e.design.key
        rec = dict(fingerprint=self.fp, phase=self.phase, material=material, rm=rm, d0=d0,
                   amplitude=[_num(v) for v in e.amplitude], impact_speed=[_num(v) for v in e.impact_speed], impacts_per_tau=[_num(v) for v in e.impacts_per_tau],
                   chi=[float(v) for v in e.chi], start=list(e.start), status=list(e.status))
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with open(self.path, "a") as fh:
            fh.write(json.dumps(rec) + "\n")
            fh.flush()
            os.fsync(fh.fileno())
        self.held[e.design.key] = rec
