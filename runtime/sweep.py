"""Parameter sweeps: many (d0, rm, chi) cases by `solve`, `simulate` or `orbit`, on one machine or many.

Local backend: numeric cases run in a numba `prange` loop, one case per chunk so that cheap and
costly cases (a few impacts against chatter) share the threads evenly; each case is independent
and runs the same operations in the same order, so results do not depend on the thread count.
Dask backend: the same chunk function runs on dask.distributed workers, many cases per task; the
numba kernels compile (or load from the on-disk cache) once per worker process, at its first task.

Every case gives one row, failures included, with a `status` column.
"""
from __future__ import annotations

import csv
import functools
import io
import itertools
import math
import time

import numba
import numpy as np

from . import dop853
from . import integrator as ig
from .files import write_atomic
from .params import InputError, Params
from .simulate import DEFAULT_INTEGRATOR, INTEGRATORS, measure, prepare

COLUMNS = ["method", "d0", "rm", "chi", "start", "periods", "status", "Ac_over_Au", "amplitude", "a1", "Omega",
           "mean", "impacts_per_cycle", "pattern", "tau1", "max_multiplier", "stable", "message"]
KEEP_EVENTS = 4096  # impacts kept per case from the measured window (for the pattern and impacts/cycle)
METHODS = ("analytic", "numeric", "orbit")


@numba.njit(cache=True)
def _run_case(i, Y0, modes, PAR, T, t0, dt, n, rtol, atol, max_events, chatter_speed, X, EVT, EVW, NKEEP, NIMP,
              STATUS, STEPS, scheme):
    """Integrate case i and store its measured window and the impacts in it (row i of the outputs).
    scheme 0: DOP853 (runtime/dop853.py), 1: DP5 (runtime/integrator.py)."""
    if scheme == 0:
        out = dop853.integrate(Y0[i], modes[i], T, t0, dt, n, PAR[i], rtol, atol, dop853.MAX_STEP, max_events,
                               10**8, chatter_speed)
    else:
        out = ig.integrate(Y0[i], modes[i], T, t0, dt, n, PAR[i], rtol, atol, 0.1, max_events, 10**8, chatter_speed)
    X[i, :] = out[0][:, 0]
    ev_t, ev_w = out[1], out[2]
    k = 0
    nimp = 0
    for j in range(ev_t.shape[0]):
        if abs(ev_w[j]) == 1:
            nimp += 1
        if ev_t[j] >= t0 and k < KEEP_EVENTS:
            EVT[i, k] = ev_t[j]
            EVW[i, k] = ev_w[j]
            k += 1
    NKEEP[i] = k
    NIMP[i] = nimp
    STATUS[i] = out[8]
    STEPS[i] = out[9]


@numba.njit(cache=True)
def _outputs(N, n):
    return (np.full((N, n), np.nan), np.full((N, KEEP_EVENTS), np.nan), np.zeros((N, KEEP_EVENTS), dtype=np.int64),
            np.zeros(N, dtype=np.int64), np.zeros(N, dtype=np.int64), np.zeros(N, dtype=np.int64),
            np.zeros(N, dtype=np.int64))


@numba.njit(parallel=True, cache=True)
def integrate_many(Y0, modes, PAR, T, t0, dt, n, rtol, atol, max_events, chatter_speed, scheme=0):
    """Integrate N cases side by side (prange). Returns x1 samples (N x n), the impacts of the
    measured window (times, walls; N x KEEP_EVENTS, padded), their counts, the total number of
    impacts, the status and the step count of every case."""
    X, EVT, EVW, NKEEP, NIMP, STATUS, STEPS = _outputs(Y0.shape[0], n)
    for i in numba.prange(Y0.shape[0]):
        _run_case(i, Y0, modes, PAR, T, t0, dt, n, rtol, atol, max_events, chatter_speed, X, EVT, EVW, NKEEP, NIMP,
                  STATUS, STEPS, scheme)
    return X, EVT, EVW, NKEEP, NIMP, STATUS, STEPS


@numba.njit(cache=True)
def integrate_many_serial(Y0, modes, PAR, T, t0, dt, n, rtol, atol, max_events, chatter_speed, scheme=0):
    """integrate_many on one thread, without the parallel runtime (a function of its own: numba's
    cache would otherwise hand one build to both)."""
    X, EVT, EVW, NKEEP, NIMP, STATUS, STEPS = _outputs(Y0.shape[0], n)
    for i in range(Y0.shape[0]):
        _run_case(i, Y0, modes, PAR, T, t0, dt, n, rtol, atol, max_events, chatter_speed, X, EVT, EVW, NKEEP, NIMP,
                  STATUS, STEPS, scheme)
    return X, EVT, EVW, NKEEP, NIMP, STATUS, STEPS


def grid(d0s, rms, chis, starts=("limit-cycle",)):
    """All combinations, in a fixed order (chi, rm, d0, start)."""
    return [dict(d0=float(d0), rm=float(rm), chi=float(chi), start=s)
            for chi, rm, d0, s in itertools.product(chis, rms, d0s, starts)]


def _row(method, case, periods, **kw):
    row = dict.fromkeys(COLUMNS, "")
    row.update(method=method, d0=case["d0"], rm=case["rm"], chi=case["chi"], start=case.get("start", ""),
               periods=periods if method == "numeric" else "")
    row.update(kw)
    return row


def run_numeric_chunk(cases, friction, periods, measure_fraction=0.25, rtol=1e-9, atol=1e-11,
                      integrator=DEFAULT_INTEGRATOR):
    """Rows for a list of cases (one prange call). Same input, same output, whatever the threads."""
    cache, prepared, rows = {}, [], [None] * len(cases)
    for i, c in enumerate(cases):
        try:
            p = Params(d0=c["d0"], rm=c["rm"], chi=c["chi"], **friction)
            prepared.append((i, prepare(p, c.get("start", "limit-cycle"), periods, measure_fraction, start_cache=cache)))
        except InputError as exc:
            rows[i] = _row("numeric", c, periods, status="input error", message=str(exc))
    if prepared:
        first = prepared[0][1]
        Y0 = np.array([pc.y0 for _, pc in prepared])
        modes = np.array([pc.mode for _, pc in prepared], dtype=np.int64)
        PAR = np.array([pc.params.kernel_args for _, pc in prepared], float)
        run = integrate_many_serial if numba.get_num_threads() == 1 else integrate_many
        X, EVT, EVW, NKEEP, NIMP, STATUS, STEPS = run(Y0, modes, PAR, first.T, first.t0, first.dt, first.n,
                                                      rtol, atol, first.max_events, 1e-6, SCHEMES[integrator])
        for j, (i, pc) in enumerate(prepared):
            k = NKEEP[j]
            r = measure(pc, X[j], EVT[j, :k], EVW[j, :k], NIMP[j], STATUS[j], STEPS[j])
            rows[i] = _row("numeric", cases[i], periods, status=r.status, Ac_over_Au=r.Ac_over_Au,
                           amplitude=r.amplitude, a1=r.a1, Omega=r.Omega, mean=r.mean,
                           impacts_per_cycle=r.impacts_per_cycle, pattern=r.pattern)
    return rows


def run_analytic_chunk(cases, friction, periods=None):
    from .analytic import solve

    rows = []
    for c in cases:
        try:
            s = solve(params=Params(d0=c["d0"], rm=c["rm"], chi=c["chi"], **friction))
        except InputError as exc:
            rows.append(_row("analytic", c, None, status="input error", message=str(exc)))
            continue
        rows.append(_row("analytic", c, None, status="converged" if s.ok else "no valid solution",
                         Ac_over_Au=s.Ac_over_Au if s.ok else "", amplitude=s.a if s.ok else "",
                         a1=s.a if s.ok else "", Omega=s.Omega if s.ok else "", tau1=s.tau1 if s.ok else "",
                         impacts_per_cycle=2 if s.ok else "", pattern="RL" if s.ok else "",
                         message="; ".join(s.problems)))
    return rows


def run_orbit_chunk(cases, friction, periods=None):
    from .orbit import find_orbit

    rows = []
    for c in cases:
        try:
            o = find_orbit(Params(d0=c["d0"], rm=c["rm"], chi=c["chi"], **friction), "RL")
        except InputError as exc:
            rows.append(_row("orbit", c, None, status="no start", message=str(exc)))
            continue
        if not o.converged:
            rows.append(_row("orbit", c, None, status="not converged", message=o.message))
            continue
        mx = max(abs(complex(*m)) for m in o.multipliers)
        rows.append(_row("orbit", c, None, status="converged", Ac_over_Au=o.Ac_over_Au, amplitude=o.amplitude,
                         a1=o.a1, Omega=o.Omega, tau1=o.tau1, impacts_per_cycle=2, pattern="RL",
                         max_multiplier=mx, stable=o.stable))
    return rows


SCHEMES = {name: i for i, name in enumerate(INTEGRATORS)}  # the kernels' scheme switch
CHUNK_FUNCS = {"numeric": run_numeric_chunk, "analytic": run_analytic_chunk, "orbit": run_orbit_chunk}


def _chunks(seq, size):
    return [seq[i:i + size] for i in range(0, len(seq), size)]


def sweep(cases, method="numeric", friction=None, periods=400, backend="local", scheduler=None, chunk_size=None,
          progress=None, threads=None, integrator=None):
    """Rows (dicts with COLUMNS) for every case, in the order of `cases`.

    backend 'local': chunks run one after another here (numeric: prange inside a chunk);
    backend 'dask': chunks are tasks on the dask.distributed cluster at `scheduler`
    (an address, or a Client)."""
    if method not in CHUNK_FUNCS:
        raise InputError(f"--method must be one of {', '.join(METHODS)}, got {method!r}")
    friction = friction or {}
    fn = CHUNK_FUNCS[method]
    if integrator is not None and method == "numeric":
        if integrator not in SCHEMES:
            raise InputError(f"--integrator must be one of {', '.join(SCHEMES)}, got {integrator!r}")
        fn = functools.partial(fn, integrator=integrator)
    if chunk_size is None:
        chunk_size = 64 if method == "numeric" else 16
    chunks = _chunks(list(cases), chunk_size)
    rows = []
    if backend == "local":
        if threads:
            numba.set_num_threads(threads)
        with numba.parallel_chunksize(1):
            for i, ch in enumerate(chunks):
                rows += fn(ch, friction, periods)
                if progress:
                    progress(len(rows), len(cases))
        return rows
    if backend == "dask":
        try:
            from dask.distributed import Client, as_completed
        except ImportError:
            raise InputError("--backend dask needs dask.distributed: pip install 'impactdamper[dask]'") from None
        own = not hasattr(scheduler, "submit")
        if own and not scheduler:
            raise InputError("--backend dask needs --scheduler ADDRESS (e.g. tcp://10.0.0.5:8786)")
        try:
            client = Client(scheduler, timeout=20) if own else scheduler
        except OSError as exc:
            raise InputError(f"cannot reach the dask scheduler at {scheduler}: {exc}") from None
        try:
            futures = [client.submit(fn, ch, friction, periods, pure=False) for ch in chunks]
            index = {f.key: i for i, f in enumerate(futures)}
            results = [None] * len(chunks)
            done = 0
            for fut in as_completed(futures):
                results[index[fut.key]] = fut.result()
                done += len(results[index[fut.key]])
                if progress:
                    progress(done, len(cases))
        finally:
            if own:
                client.close()
        return [r for res in results for r in res]
    raise InputError(f"--backend must be 'local' or 'dask', got {backend!r}")


def write_csv(path, rows):
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=COLUMNS, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: (repr(float(v)) if isinstance(v, (float, np.floating)) and math.isfinite(v) else
                        ("" if isinstance(v, (float, np.floating)) else v)) for k, v in r.items()})
    write_atomic(path, buf.getvalue())


class Progress:
    """A one-line progress bar on stderr with elapsed time and an estimate of what is left."""

    def __init__(self, label, stream=None):
        import sys

        self.label, self.stream, self.t0 = label, stream or sys.stderr, time.time()
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.last_tenth = -1

    def __call__(self, done, total):
        el = time.time() - self.t0
        left = el / done * (total - done) if done else float("nan")
        bar = "#" * int(30 * done / total)
        line = f"{self.label} [{bar:<30}] {done}/{total}  {el:5.1f} s, ~{left:4.0f} s left"
        if self.tty:
            self.stream.write("\r" + line + ("\n" if done >= total else ""))
        elif int(10 * done / total) > self.last_tenth:  # a log file: one line per tenth
            self.last_tenth = int(10 * done / total)
            self.stream.write(line + "\n")
        self.stream.flush()
