"""The null model (runtime/null_model.py): replicates of the calibrated baseline, diagnosed the same way.

The recordings come from the test-only simulator tests/diagnose_catalogue.py (solve_ivp, its own force
laws); the replicates from the project's event-driven simulator. Physics, not the code's own output,
sets the expectations: a clean recording and its replicates move alike (amplitude, impact rate), so the
pipeline misfits them alike; a recording with a guide's drag the baseline lacks misfits beyond them.
"""
import zlib

import numpy as np
import pytest

from impactdamper.runtime import null_model
from impactdamper.runtime.baseline import build_context
from impactdamper.runtime.recording import load_recording

from diagnose_catalogue import PAPER, simulate, write

DAMP = dict(m=0.056, d=0.024, chi=0.75)  # rm = 0.1, d0 = 1.2 (as tests/test_diagnose.py)


def _ctx(tmp_path, name, effect=None, magnitude=0.0, noise=3e-6):
    t, X = simulate(PAPER, damper=DAMP, effect=effect, magnitude=magnitude, noise=noise,
                    seed=zlib.crc32(name.encode()) % 1000)
    return build_context(load_recording(write(tmp_path, name, t, X, PAPER, DAMP)))


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    ctx = _ctx(tmp_path_factory.mktemp("n"), "clean")
    return ctx, null_model.replicates(ctx, 2, seed=7)


def test_replicates_move_like_the_recording(clean):
    ctx, reps = clean
    amp = 0.5 * np.ptp(ctx.x[len(ctx.x) // 2:])
    for rec, status, law in reps:
        assert status == "ok"
        x = rec.displacement
        assert abs(0.5 * np.ptp(x[len(x) // 2:]) / amp - 1) < 0.15
        assert len(rec.time) > 0.9 * len(ctx.t) and np.allclose(np.diff(rec.time), ctx.dt)


def test_replicates_are_seeded(clean):
    ctx, reps = clean
    again = null_model.replicates(ctx, 2, seed=7)
    assert all(np.array_equal(a[0].displacement, b[0].displacement) for a, b in zip(reps, again))
    other = null_model.replicates(ctx, 1, seed=8)
    assert not np.array_equal(other[0][0].displacement, reps[0][0].displacement)


def test_clean_recording_misfits_like_its_replicates(clean):
    ctx, _ = clean
    null = null_model.null_statistics(ctx, k=2)
    assert null["replicates"] == 2 and not null["notes"]
    imp = ctx.imp is not None and len(ctx.imp.t)
    assert all(abs(n / imp - 1) < 0.35 for n in null["impacts"])  # the same impact rate, within chaos
    for name, g in ctx.groups.items():
        f = null_model.floor(null, name)
        assert f is not None and 0.5 < g.misfit / f < 1.8, (name, g.misfit, f)


def test_missing_drag_misfits_beyond_the_floor(tmp_path):
    # a strong viscous drag of the loose mass on its guide: the paper's model has none
    ctx = _ctx(tmp_path, "drag", effect="secondary_friction", magnitude=0.4)
    null = null_model.null_statistics(ctx, k=2)
    worst = max(ctx.groups[n].misfit / null_model.floor(null, n) for n in ctx.groups)
    assert worst > 2.0
