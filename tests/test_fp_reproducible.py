"""The test-side simulators give the same bits whatever BLAS kernel the CPU selects (tests/fp_reproducible.py)."""
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fp_reproducible import fixed_order_dot, fixed_order_norm2, reproducible
from scipy.integrate._ivp import rk

HERE = Path(__file__).resolve().parent

# one second of a damper recording of the blind simulator, its state at the end printed to the last bit
SCRIPT = """
import sys; sys.path.insert(0, {here!r})
import numpy as np
from blind_sim import simulate, system_from_nondim
s = system_from_nondim(0.56, 763.0, 0.01, 5.0, -0.05, -0.01, 0.009, rm=0.1, d0=1.0, chi=0.7)
r = simulate(s, [0.02, 0.0, 0.0, 0.0], 1.0, np.array([1.0]))
print(len(r.impacts), *[float(v).hex() for v in r.y[:, -1]])
"""


def _run(env_extra):
    env = dict(os.environ, **env_extra)
    out = subprocess.run([sys.executable, "-c", SCRIPT.format(here=str(HERE))], env=env, capture_output=True,
                         text=True, check=True, timeout=600)
    return out.stdout.split()


def test_the_blind_simulator_gives_the_same_bits_with_another_blas_kernel():
    ref = _run({})
    assert int(ref[0]) > 5  # impacts: the motion is the sensitive kind
    assert _run({"OPENBLAS_CORETYPE": "Prescott", "NPY_DISABLE_CPU_FEATURES": "X86_V3"}) == ref


def _sequential(a, b):  # sum_j a[..., j] b[j] in order, one elementwise product at a time
    acc = a[..., 0, None] * b[0] if b.ndim == 2 else a[..., 0] * b[0]
    for j in range(1, a.shape[-1]):
        acc = acc + (a[..., j, None] * b[j] if b.ndim == 2 else a[..., j] * b[j])
    return acc


def test_fixed_order_products_are_the_sequential_sums_bit_for_bit():
    rng = np.random.default_rng(1)
    for _ in range(300):
        p, m, q = (int(v) for v in rng.integers(1, 14, 3))
        for a, b in ((rng.normal(size=(m, p)), rng.normal(size=p)), (rng.normal(size=(p, m)).T, rng.normal(size=p)),
                     (rng.normal(size=(m, p)), rng.normal(size=(p, q))), (rng.normal(size=p), rng.normal(size=p)),
                     (rng.normal(size=p), rng.normal(size=(p, q)))):
            r = fixed_order_dot(a, b)
            assert np.shape(r) == np.shape(np.dot(a, b)) and np.array_equal(r, _sequential(a, b))
            assert np.allclose(r, np.dot(a, b), rtol=1e-12, atol=1e-12)
    x = rng.normal(size=9)
    assert fixed_order_norm2(x) == pytest.approx(np.linalg.norm(x), rel=1e-14)


def test_scipy_is_restored_after_and_on_error():
    real = rk.np

    @reproducible
    def fails():
        assert rk.np is not real
        raise KeyError

    with pytest.raises(KeyError):
        fails()
    assert rk.np is real
