"""Bit-reproducible scipy Runge-Kutta steps for the test-side simulators.

A recording of impacting motion must be the same on every machine: the blind catalogue promises that a
recording depends on its seed only, and tests name seeds. scipy's explicit Runge-Kutta methods combine
their stages with np.dot and measure the error with np.linalg.norm, which call BLAS; the BLAS kernel is
chosen per CPU and sums in its own order, so the last bit of a step differs between CPUs, and chaotic
impacting motion grows that bit into another recording (blind seed 108 under OPENBLAS_CORETYPE=Prescott
and =Haswell: two different recordings; the catalogue of one machine failed ten tests on another).

`reproducible` (a decorator) runs a function with scipy.integrate._ivp.rk's np.dot and the norms of rk and
common (the initial step's) replaced by sums in a fixed order of elementwise IEEE products and an exactly
rounded sum of squares (the same bits on any machine), and restores them after.
"""
from __future__ import annotations

import functools
import math
import types

import numpy as np
from scipy.integrate._ivp import common, rk

_real_np, _real_norm, _real_common_norm = rk.np, rk.norm, common.norm


def fixed_order_dot(a, b):
    """np.dot for 1-D and 2-D operands, summed over the inner index in order j = 0, 1, ...: the products
    laid out along the first axis and reduced over it, which numpy does row after row with elementwise
    adds (the same bits on every SIMD width). A single column is padded to two: numpy reduces a
    contiguous axis pairwise, in an unrolled order of its own."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.ndim == 2 and b.ndim == 1 and a.shape[0] > 1:  # the stage sums' case, kept short
        return np.add.reduce(np.ascontiguousarray(a.T * b[:, None]), axis=0)
    if a.ndim not in (1, 2) or b.ndim not in (1, 2):
        raise ValueError(f"fixed_order_dot: {a.ndim}-D and {b.ndim}-D operands")
    at = a.T  # inner index first
    if b.ndim == 1:
        prod = at * (b[:, None] if a.ndim == 2 else b)
    else:
        prod = at[:, :, None] * b[:, None, :] if a.ndim == 2 else at[:, None] * b
    rows = np.ascontiguousarray(prod.reshape(len(prod), -1))  # C order: the reduced axis outermost
    if rows.shape[1] == 1:
        rows = np.hstack([rows, np.zeros_like(rows)])
        return np.add.reduce(rows, axis=0)[:1].reshape(prod.shape[1:])
    return np.add.reduce(rows, axis=0).reshape(prod.shape[1:])


def fixed_order_norm2(x):
    """The Euclidean norm, its squares summed exactly rounded (math.fsum: no order to depend on)."""
    return math.sqrt(math.fsum(float(v) * float(v) for v in np.ravel(x)))


def _module_like(real, name, **replaced):
    """A module with every attribute of `real` (copied, so rk.py's many np.* look-ups stay fast) but
    `replaced`."""
    m = types.ModuleType(name)
    m.__dict__.update({k: v for k, v in vars(real).items() if not k.startswith("__")})
    m.__dict__.update(replaced)
    return m


def _norm(x, *args, **kw):
    if args or kw:
        raise ValueError("fp_reproducible: only the plain vector 2-norm is replaced")
    return fixed_order_norm2(x)


_NUMPY = _module_like(_real_np, "numpy_fixed_order", dot=fixed_order_dot,
                      linalg=_module_like(_real_np.linalg, "numpy_fixed_order.linalg", norm=_norm))


def _rms_norm(x):  # scipy.integrate._ivp.common.norm: RMS of the vector
    x = np.asarray(x)
    return fixed_order_norm2(x) / x.size**0.5


_depth = 0


def reproducible(fn):
    @functools.wraps(fn)
    def run(*args, **kw):
        global _depth
        if _depth == 0:
            rk.np, rk.norm, common.norm = _NUMPY, _rms_norm, _rms_norm
        _depth += 1
        try:
            return fn(*args, **kw)
        finally:
            _depth -= 1
            if _depth == 0:
                rk.np, rk.norm, common.norm = _real_np, _real_norm, _real_common_norm
    return run
