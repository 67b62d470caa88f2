"""Parameter sweeps: many (d0, rm, chi) cases by `solve`, `simulate` or `orbit`, on one machine or many.

Local backend: numeric cases run in a numba `prange` loop, one case per chunk so that cheap and
costly cases (a few impacts against chatter) share the threads evenly; each case is independent
and runs the same operations in the same order, so results do not depend on the thread count.
Dask backend: the same chunk function runs on dask.distributed workers, many cases per task; the
numba kernels compile (or load from the on-disk cache) once per worker process, at its first task.

Every case gives one row, failures included, with a `status` column, all its parameters and, with a
rig, its SI values. Writing to a file, finished chunks are appended to OUT.partial as they come back
and OUT is written when the last case is done; a killed or interrupted sweep resumes from there.
"""
from __future__ import annotations

import csv
import functools
import io
import itertools
import math
import os
import signal
import sys
import threading
import time
from pathlib import Path

import numba
import numpy as np

from . import dop853
from . import integrator as ig
from .files import write_atomic
from .params import FRICTION, InputError, Params
from .simulate import DEFAULT_INTEGRATOR, INTEGRATORS, measure, prepare

COLUMNS = ["case", "method", "d0", "rm", "chi", "alpha", "beta", "gamma", "start", "periods", "status", "Ac_over_Au",
           "amplitude", "a1", "Omega", "mean", "impacts_per_cycle", "impact_speed_max", "pattern", "tau1",
           "max_multiplier", "stable", "message"]
# CSV column names (units in the name: _nondim is the paper's non-dimensional scaling, see README "Units")
CSV_NAMES = {"d0": "d0_nondim", "rm": "rm_nondim", "chi": "chi_nondim", "alpha": "alpha_nondim",
             "beta": "beta_nondim", "gamma": "gamma_nondim", "periods": "periods_natural",
             "amplitude": "amplitude_nondim", "a1": "a1_nondim", "Omega": "Omega_nondim", "mean": "mean_nondim",
             "tau1": "tau1_nondim", "impact_speed_max": "impact_speed_max_nondim"}
# with a rig: its SI description and the measures in SI beside the non-dimensional ones
RIG_COLUMNS = ["rig_M_kg", "rig_k_N_per_m", "rig_x0_m", "clearance_d_mm", "amplitude_mm", "mean_mm", "frequency_Hz",
               "impacts_per_s", "impact_speed_max_m_per_s"]
KEEP_EVENTS = 4096  # events kept per case: the tail of the measured window (the pattern reads the end of the run)
METHODS = ("analytic", "numeric", "orbit")


@numba.njit(cache=True)
def _run_case(i, Y0, modes, PAR, T, t0, dt, n, rtol, atol, max_events, chatter_speed, X, EVT, EVW, NKEEP, NIMP,
              NWIN, STATUS, STEPS, VMAX, scheme):
    """Integrate case i and store its measured window (row i of the outputs): the samples, the last
    KEEP_EVENTS events, the number of all impacts in the window (counted, not capped) and their
    largest closing speed. scheme 0: DOP853 (runtime/dop853.py), 1: DP5 (runtime/integrator.py)."""
    if scheme == 0:
        out = dop853.integrate(Y0[i], modes[i], T, t0, dt, n, PAR[i], rtol, atol, dop853.MAX_STEP, max_events,
                               10**8, chatter_speed)
    else:
        out = ig.integrate(Y0[i], modes[i], T, t0, dt, n, PAR[i], rtol, atol, 0.1, max_events, 10**8, chatter_speed)
    X[i, :] = out[0][:, 0]
    ev_t, ev_w, ev_v = out[1], out[2], out[3]
    nev = ev_t.shape[0]
    nimp = 0
    nwin = 0
    vmax = 0.0
    first = nev
    for j in range(nev):
        if ev_t[j] >= t0 and first == nev:
            first = j
        if abs(ev_w[j]) == 1:
            nimp += 1
            if ev_t[j] >= t0:
                nwin += 1
                vmax = max(vmax, abs(ev_v[j]))
    k = 0
    for j in range(max(first, nev - KEEP_EVENTS), nev):
        EVT[i, k] = ev_t[j]
        EVW[i, k] = ev_w[j]
        k += 1
    NKEEP[i] = k
    NIMP[i] = nimp
    NWIN[i] = nwin
    STATUS[i] = out[8]
    STEPS[i] = out[9]
    VMAX[i] = vmax


@numba.njit(cache=True)
def _outputs(N, n):
    return (np.full((N, n), np.nan), np.full((N, KEEP_EVENTS), np.nan), np.zeros((N, KEEP_EVENTS), dtype=np.int64),
            np.zeros(N, dtype=np.int64), np.zeros(N, dtype=np.int64), np.zeros(N, dtype=np.int64),
            np.zeros(N, dtype=np.int64), np.zeros(N, dtype=np.int64), np.zeros(N))


@numba.njit(parallel=True, cache=True)
def integrate_many(Y0, modes, PAR, T, t0, dt, n, rtol, atol, max_events, chatter_speed, scheme=0):
    """Integrate N cases side by side (prange). Returns x1 samples (N x n), the last impacts of the
    measured window (times, walls; N x KEEP_EVENTS, padded), their counts, the total number of
    impacts, the number of impacts in the measured window, the status, the step count and the largest
    impact closing speed in the window of every case."""
    X, EVT, EVW, NKEEP, NIMP, NWIN, STATUS, STEPS, VMAX = _outputs(Y0.shape[0], n)
    for i in numba.prange(Y0.shape[0]):
        _run_case(i, Y0, modes, PAR, T, t0, dt, n, rtol, atol, max_events, chatter_speed, X, EVT, EVW, NKEEP, NIMP,
                  NWIN, STATUS, STEPS, VMAX, scheme)
    return X, EVT, EVW, NKEEP, NIMP, NWIN, STATUS, STEPS, VMAX


@numba.njit(cache=True)
def integrate_many_serial(Y0, modes, PAR, T, t0, dt, n, rtol, atol, max_events, chatter_speed, scheme=0):
    """integrate_many on one thread, without the parallel runtime (a function of its own: numba's
    cache would otherwise hand one build to both)."""
    X, EVT, EVW, NKEEP, NIMP, NWIN, STATUS, STEPS, VMAX = _outputs(Y0.shape[0], n)
    for i in range(Y0.shape[0]):
        _run_case(i, Y0, modes, PAR, T, t0, dt, n, rtol, atol, max_events, chatter_speed, X, EVT, EVW, NKEEP, NIMP,
                  NWIN, STATUS, STEPS, VMAX, scheme)
    return X, EVT, EVW, NKEEP, NIMP, NWIN, STATUS, STEPS, VMAX


def grid(d0s, rms, chis, starts=("limit-cycle",)):
    """All combinations, in a fixed order (chi, rm, d0, start)."""
    return [dict(d0=float(d0), rm=float(rm), chi=float(chi), start=s)
            for chi, rm, d0, s in itertools.product(chis, rms, d0s, starts)]


def _row(method, case, periods, **kw):
    row = dict.fromkeys(COLUMNS, "")
    row.update({k: case[k] for k in ("case",) + FRICTION if k in case})
    row.update(method=method, d0=case["d0"], rm=case["rm"], chi=case["chi"], start=case.get("start", ""),
               periods=periods if method == "numeric" else "")
    row.update(kw)
    return row


def run_numeric_chunk(cases, friction, periods, measure_fraction=0.25, rtol=1e-9, atol=1e-11,
                      integrator=DEFAULT_INTEGRATOR):
    """Rows for a list of cases (one prange call). Same input, same output, whatever the threads.
    A case may carry its own alpha, beta, gamma (they override `friction`)."""
    cache, prepared, rows = {}, [], [None] * len(cases)
    for i, c in enumerate(cases):
        try:
            fr = {**friction, **{k: c[k] for k in FRICTION if k in c}}
            p = Params(d0=c["d0"], rm=c["rm"], chi=c["chi"], **fr)
            prepared.append((i, prepare(p, c.get("start", "limit-cycle"), periods, measure_fraction, start_cache=cache)))
        except InputError as exc:
            rows[i] = _row("numeric", c, periods, status="input error", message=str(exc))
    if prepared:
        first = prepared[0][1]
        Y0 = np.array([pc.y0 for _, pc in prepared])
        modes = np.array([pc.mode for _, pc in prepared], dtype=np.int64)
        PAR = np.array([pc.params.kernel_args for _, pc in prepared], float)
        run = integrate_many_serial if numba.get_num_threads() == 1 else integrate_many
        X, EVT, EVW, NKEEP, NIMP, NWIN, STATUS, STEPS, VMAX = run(Y0, modes, PAR, first.T, first.t0, first.dt, first.n,
                                                            rtol, atol, first.max_events, 1e-6,
                                                            SCHEMES[integrator])
        for j, (i, pc) in enumerate(prepared):
            k = NKEEP[j]
            r = measure(pc, X[j], EVT[j, :k], EVW[j, :k], NIMP[j], STATUS[j], STEPS[j], n_window_impacts=NWIN[j])
            rows[i] = _row("numeric", cases[i], periods, status=r.status, Ac_over_Au=r.Ac_over_Au,
                           amplitude=r.amplitude, a1=r.a1, Omega=r.Omega, mean=r.mean,
                           impacts_per_cycle=r.impacts_per_cycle, pattern=r.pattern,
                           impact_speed_max=float(VMAX[j]) if NWIN[j] else "")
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


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C during a sweep: the finished cases are kept in the partial file."""


class _StopBetweenChunks:
    """Ctrl-C while a compiled kernel runs would surface as a SystemError from numba's dispatcher
    (an exception set under a returned result); so Ctrl-C only sets a flag, read between chunks."""

    def __enter__(self):
        self.requested, self.old = False, None
        if threading.current_thread() is threading.main_thread():
            self.old = signal.signal(signal.SIGINT, self._handler)
        return self

    def _handler(self, signum, frame):
        if not self.requested:
            sys.stderr.write("\nCtrl-C: stopping after the chunk that is running\n")
        self.requested = True

    def __exit__(self, *exc):
        if self.old is not None:
            signal.signal(signal.SIGINT, self.old)


def partial_path(out):
    """Where a sweep writing `out` keeps its finished rows until the last case is done."""
    out = Path(out)
    return out.with_name(out.name + ".partial")


def sweep(cases, method="numeric", friction=None, periods=400, backend="local", scheduler=None, chunk_size=None,
          progress=None, threads=None, out=None, resume=False, rig=None, integrator=None):
    """Rows (dicts with COLUMNS) for every case, in the order of `cases` (column `case` is the index).

    backend 'local': chunks run one after another here (numeric: prange inside a chunk);
    backend 'dask': chunks are tasks on the dask.distributed cluster at `scheduler`
    (an address, or a Client); a task lost with a worker is run again on another.

    out: the CSV to write. Rows are appended to OUT.partial as chunks finish (one write per chunk,
    so a killed run leaves whole rows); when every case is done, OUT is written (rows sorted by
    case index) and OUT.partial removed. resume=True continues from OUT.partial (or OUT), running
    only the cases not in it; the result is the CSV an uninterrupted run writes. With `out`, the rows
    returned are read back from OUT. rig (params.Rig): SI columns beside the non-dimensional ones."""
    if method not in CHUNK_FUNCS:
        raise InputError(f"--method must be one of {', '.join(METHODS)}, got {method!r}")
    friction = dict(friction or {})
    fr = Params(**friction)
    # a case may carry its own friction (design samples it); the others take `friction`
    cases = [dict(c, case=i, **{k: c.get(k, getattr(fr, k)) for k in FRICTION})
             for i, c in enumerate(cases)]
    fn = CHUNK_FUNCS[method]
    if backend not in ("local", "dask"):
        raise InputError(f"--backend must be 'local' or 'dask', got {backend!r}")
    if backend == "dask" and not scheduler:
        raise InputError("--backend dask needs --scheduler ADDRESS (e.g. tcp://10.0.0.5:8786)")
    if integrator is not None and method == "numeric":
        if integrator not in SCHEMES:
            raise InputError(f"--integrator must be one of {', '.join(SCHEMES)}, got {integrator!r}")
        fn = functools.partial(fn, integrator=integrator)
    if chunk_size is None:
        chunk_size = 64 if method == "numeric" else 16
    sink = _Sink(out, cases, method, periods, rig, resume) if out is not None else None
    todo = [c for c in cases if sink is None or c["case"] not in sink.done]
    done = len(cases) - len(todo)
    chunks = _chunks(todo, chunk_size)
    rows = []

    def finished(chunk_rows):
        nonlocal done
        if sink is not None:
            sink.append(chunk_rows)
        else:
            rows.extend(chunk_rows)
        done += len(chunk_rows)
        if progress:
            progress(done, len(cases))

    try:
        if backend == "local":
            if threads:
                numba.set_num_threads(threads)
            with numba.parallel_chunksize(1), _StopBetweenChunks() as stop:
                for ch in chunks:
                    finished(fn(ch, friction, periods))
                    if stop.requested:
                        raise KeyboardInterrupt
        else:
            _run_dask(fn, chunks, friction, periods, scheduler, finished)
    except BaseException as exc:
        if sink is not None:
            sink.close(failed=True)
        if sink is None or not isinstance(exc, KeyboardInterrupt):
            raise
        raise SweepInterrupted(f"{done} of {len(cases)} cases are kept in {sink.partial}; run the same command "
                               "with --resume to continue") from None
    if sink is None:
        rows.sort(key=lambda r: r["case"])
        return rows
    sink.finish()
    return read_csv(out)


def _run_dask(fn, chunks, friction, periods, scheduler, finished):
    try:
        from dask.distributed import Client, as_completed
    except ImportError:
        raise InputError("--backend dask needs dask.distributed on this machine and on every worker: "
                         "`make wheel`, then pip install dist/impactdamper-*.whl 'dask[distributed]'") from None
    own = not hasattr(scheduler, "submit")
    try:
        client = Client(scheduler, timeout=20) if own else scheduler
    except OSError as exc:
        raise InputError(f"cannot reach the dask scheduler at {scheduler}: {exc}") from None
    futures = []
    try:
        # a task lost with its worker is rescheduled by dask itself (distributed.scheduler.allowed-failures)
        futures = [client.submit(fn, ch, friction, periods, pure=False) for ch in chunks]
        for fut in as_completed(futures):
            finished(fut.result())
    except KeyboardInterrupt:
        client.cancel(futures)
        raise
    finally:
        if own:
            client.close()


def _cell(v):
    """One CSV field: floats by repr (round-trip exact), NaN/inf empty, no line breaks."""
    if isinstance(v, (bool, np.bool_)):
        return str(bool(v))
    if isinstance(v, (float, np.floating)):
        return repr(float(v)) if math.isfinite(v) else ""
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    return str(v).replace("\r", " ").replace("\n", " ")


def csv_header(rig=None):
    return [CSV_NAMES.get(k, k) for k in COLUMNS] + (RIG_COLUMNS if rig is not None else [])


def _si(row, rig):
    def num(k):
        v = row.get(k, "")
        return float(v) if isinstance(v, (int, float, np.floating)) and not isinstance(v, bool) else float("nan")

    return [rig.M, rig.k, rig.x0, rig.metres(2 * row["d0"]) * 1e3, rig.metres(num("amplitude")) * 1e3,
            rig.metres(num("mean")) * 1e3, rig.hertz(num("Omega")), num("impacts_per_cycle") * rig.hertz(num("Omega")),
            num("impact_speed_max") * rig.x0 * rig.omega]


def csv_line(row, rig=None):
    buf = io.StringIO()
    vals = [row.get(k, "") for k in COLUMNS] + (_si(row, rig) if rig is not None else [])
    csv.writer(buf, lineterminator="\n").writerow([_cell(v) for v in vals])
    return buf.getvalue()


def write_csv(path, rows, rig=None):
    """All rows in one CSV (written atomically), in the order given."""
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(csv_header(rig))
    write_atomic(path, buf.getvalue() + "".join(csv_line(r, rig) for r in rows))


def _value(text):
    if text in ("True", "False"):
        return text == "True"
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text


def read_csv(path):
    """Rows of a sweep CSV with the in-memory keys (COLUMNS; numbers as numbers, RIG_COLUMNS as named)."""
    back = {v: k for k, v in CSV_NAMES.items()}
    with open(path, newline="") as fh:
        return [{back.get(k, k): (_value(v) if k not in ("pattern", "message", "method", "start", "status") else v)
                 for k, v in r.items()} for r in csv.DictReader(fh)]


# the columns that say which case a row is: a partial file is resumed only if they match the sweep's cases
_IDENTITY = ["case", "method", "d0", "rm", "chi", "alpha", "beta", "gamma", "start", "periods"]


class _Sink:
    """Rows appended to OUT.partial as chunks finish; OUT written at the end, sorted by case index."""

    def __init__(self, out, cases, method, periods, rig, resume):
        self.out, self.partial, self.rig = Path(out), partial_path(out), rig
        header = ",".join(csv_header(rig)) + "\n"
        self.lines = {}
        if self.out.is_dir():
            raise InputError(f"{out}: is a folder; --out needs a file name")
        if not resume and self.partial.exists():
            raise InputError(f"{self.partial} holds the finished cases of an interrupted sweep: add --resume to "
                             "continue it, or delete it to start again")
        source = self.partial if self.partial.exists() else self.out if resume and self.out.exists() else None
        if source is not None:
            self._load(source, header, cases, method, periods)
        if resume and source is None:
            raise InputError(f"--resume: neither {self.partial} nor {self.out} exists; nothing to resume")
        self.done = set(self.lines)
        if source is not self.partial:
            write_atomic(self.partial, header + "".join(self.lines[i] for i in sorted(self.lines)))
        self.fd = os.open(self.partial, os.O_WRONLY | os.O_APPEND)
        self.header = header

    def _load(self, source, header, cases, method, periods):
        text = source.read_text()
        if not text.startswith(header):
            raise InputError(f"--resume: {source} has other columns than this sweep writes (another version, or a "
                             "rig given in one run and not the other)")
        body = text[len(header):]
        if body and not body.endswith("\n"):  # a row cut short (not written by this code, but be safe)
            body = body[:body.rfind("\n") + 1]
        names = csv_header(self.rig)
        for line in body.splitlines(keepends=True):
            fields = next(csv.reader([line]))
            got = dict(zip(names, fields))
            try:
                i = int(got["case"])
            except (KeyError, ValueError):
                raise InputError(f"--resume: {source} has a row that is not a sweep row: {line.strip()!r}") from None
            if not 0 <= i < len(cases):
                raise InputError(f"--resume: {source} has case {i}; this sweep has {len(cases)} cases")
            want = next(csv.reader([csv_line(_row(method, cases[i], periods), self.rig)]))
            want = dict(zip(names, want))
            for k in _IDENTITY:
                if got[CSV_NAMES.get(k, k)] != want[CSV_NAMES.get(k, k)]:
                    raise InputError(f"--resume: {source} was written by another sweep (case {i}: "
                                     f"{CSV_NAMES.get(k, k)} = {got[CSV_NAMES.get(k, k)]!r}, this sweep has "
                                     f"{want[CSV_NAMES.get(k, k)]!r})")
            self.lines.setdefault(i, line)

    def append(self, rows):
        lines = [(r["case"], csv_line(r, self.rig)) for r in rows]
        os.write(self.fd, "".join(t for _, t in lines).encode())  # one write per chunk: whole rows, even if killed
        os.fsync(self.fd)
        for i, t in lines:
            self.lines.setdefault(i, t)

    def close(self, failed=False):
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None
        if failed and not self.lines:  # nothing to keep: leave no file behind
            self.partial.unlink(missing_ok=True)

    def finish(self):
        self.close()
        write_atomic(self.out, self.header + "".join(self.lines[i] for i in sorted(self.lines)))
        self.partial.unlink()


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
