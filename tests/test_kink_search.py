"""The compiled kink search (runtime/kink_search.py) against the local model's full least squares: the
quartic background written in (t - tau), the ramp and the acceleration jump, all seven columns solved by
numpy at every trial time, with and without a whitener, for a kink and for a contact of finite duration."""
import subprocess
import sys

import numpy as np
import pytest
from scipy.linalg import cholesky, solve_triangular

from impactdamper.runtime.impacts import _ramp
from impactdamper.runtime.kink_search import background_projection, refine_shift, shift_rss


def _full_rss(ts, xs, Tc, sh, Lw):
    tau = sh - (Tc / 2 if Tc > 0 else 0.0)
    s = ts - tau
    V = np.column_stack([s**p for p in range(5)] + [_ramp(s, Tc), np.where(s > 0, s**2, 0.0)])
    V, xs = Lw @ V, Lw @ xs
    coef = np.linalg.lstsq(V, xs, rcond=None)[0]
    return float(np.sum((xs - V @ coef) ** 2))


def _window(seed, n=90, dt=5e-4):
    rng = np.random.default_rng(seed)
    ts = (np.arange(n) - n // 2 + rng.uniform(-0.5, 0.5)) * dt
    kink = rng.uniform(-1, 1) * dt
    xs = 1e-3 * (0.3 + 2 * ts - 30 * ts**2) + 0.05 * np.maximum(ts - kink, 0) + 1e-6 * rng.standard_normal(n)
    return ts, xs, dt, kink


def _ar1_whitener(n, phi=0.7):
    C = phi ** np.abs(np.subtract.outer(np.arange(n), np.arange(n)))
    return solve_triangular(cholesky(C, lower=True), np.eye(n), lower=True)


@pytest.mark.parametrize("whiten", [False, True])
@pytest.mark.parametrize("Tc", [0.0, 3e-3])
def test_shift_rss_equals_full_least_squares(whiten, Tc):
    for seed in range(3):
        ts, xs, dt, _ = _window(seed)
        Lw = _ar1_whitener(len(ts)) if whiten else np.eye(len(ts))
        r0, Q, QT = background_projection(ts, Lw @ xs, Lw if whiten else None)
        for sh in np.linspace(-1.5, 1.5, 7) * dt:
            want = _full_rss(ts, xs, Tc, sh, Lw)
            got = shift_rss(ts, r0, Q, QT, Lw if whiten else np.zeros((1, 1)), whiten, Tc, sh)
            assert got == pytest.approx(want, rel=1e-8)


def test_refine_finds_the_kink():
    """A kink between samples with next to no noise (1 nm on 1 mm): the search's time within a hundredth
    of a sample, at a minimum of the residual (positive curvature)."""
    for seed in range(3):
        ts, _, dt, kink = _window(seed)
        rng = np.random.default_rng(100 + seed)
        clean = 1e-3 * (0.3 + 2 * ts - 30 * ts**2) + 0.05 * np.maximum(ts - kink, 0) + 1e-9 * rng.standard_normal(len(ts))
        r0, Q, QT = background_projection(ts, clean)
        sh, curv = refine_shift(ts, r0, Q, QT, np.zeros((1, 1)), False, 0.0, dt)
        assert abs(sh - kink) < 0.01 * dt
        assert curv > 0


def test_runtime_does_not_import_sympy():
    """diagnose's start-up: the effects' names and orders come from generated/, not from SymPy."""
    code = "import sys, impactdamper.runtime.diagnose, impactdamper.runtime.identify; print('sympy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
