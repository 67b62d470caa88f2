"""`make bench`: the project's integrators and solver against their best peers, measured in one run.

Writes benchmarks/RESULTS.md (or --out). Everything is measured in this run on this machine:

- per case: six cases (d0 in {0.6, 1.0, 1.6}, rm in {0.08, 0.15}, chi 0.8), 400 natural periods from
  the grown limit cycle; every method timed the same way: interleaved rounds (each round runs every
  method on every case once), the minimum over the rounds per case, compilation excluded (a warm-up
  call first); the C program times its own integration loop per case;
- accuracy 1, the full state at tau = 3 natural periods against a run at rtol 1e-14, max over the six
  cases; each peer runs at the loosest tolerance of LADDER that is as accurate as the project at its
  default (equal accuracy);
- accuracy 2, long-run statistics (amplitude, frequency) of three periodic cases over 400 periods
  against the project's DOP853 at rtol 1e-12;
- thread scaling, rows identical whatever the thread count, the paper's grid, analytic solves per
  second, CLI start-up cold and warm.

--quick: two cases, 100 periods, two rounds, no LSODA and solve_ivp timing: a check that it runs.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np
import scipy

sys.path.insert(0, str(Path(__file__).resolve().parent))
import peers  # noqa: E402

from impactdamper.runtime import dop853  # noqa: E402
from impactdamper.runtime import integrator as ig  # noqa: E402
from impactdamper.runtime.params import Params  # noqa: E402
from impactdamper.runtime.simulate import dominant_frequency, prepare  # noqa: E402
from impactdamper.runtime.sweep import grid, integrate_many, integrate_many_serial, sweep  # noqa: E402

HERE = Path(__file__).resolve().parent
RTOL = 1e-9  # the project's default (simulate, sweep)
ATOL_RATIO = 1e-2  # atol = rtol / 100 for every method (the project's default pair 1e-9, 1e-11)
LADDER = (1e-7, 3e-8, 1e-8, 3e-9, 1e-9, 3e-10, 1e-10, 3e-11, 1e-11, 3e-12, 1e-12)
CASES = [(d0, rm, 0.8) for d0 in (0.6, 1.0, 1.6) for rm in (0.08, 0.15)]
PERIODIC = [(0.4, 0.15, 0.8), (0.8, 0.12, 0.8), (1.0, 0.08, 0.9)]  # periodic attractors (RLLLRR, RLLR, RLLR)
TUNE_CASE = (0.8, 0.12, 0.8)  # the numbalsoda loop's output-chunk length is chosen on this case (not timed below)
CHUNKS = (2, 4, 8, 16, 32, 64)
EARLY = 3 * 2 * math.pi  # tau at which the full state is compared


def machine():
    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return dict(text=f"{platform.platform()}; CPU: {cpu}; nproc {os.cpu_count()}; Python {platform.python_version()}, "
                     f"numpy {np.__version__}, scipy {scipy.__version__}, numba {numba.__version__}",
                load=load)


def params_of(c):
    return np.array(c.params.kernel_args, float)


# --- the methods: run(case, rtol, T=None) -> (x1 samples, final state, impacts, ok) ---------------
def _ours(integrate, max_step):
    def run(c, rtol, T=None):
        out = integrate(c.y0, c.mode, c.T if T is None else T, c.t0 if T is None else T, c.dt, c.n if T is None else 1,
                        params_of(c), rtol, rtol * ATOL_RATIO, max_step, c.max_events, 10**8, 1e-6)
        return out[0][:, 0], out[5], out[4], out[8] == ig.OK
    return run


OURS = _ours(dop853.integrate, dop853.MAX_STEP)
DP5 = _ours(ig.integrate, 0.1)


def nbl(solver, chunk):
    return lambda c, rtol, T=None: peers.run_numbalsoda(c, solver, rtol, rtol * ATOL_RATIO, chunk, T)


def ivp(c, rtol, T=None):
    return peers.run_solve_ivp(c, rtol, rtol * ATOL_RATIO, T)


def c_runner(exe):
    def run(c, rtol, T=None):
        amp, y, nimp, ok, secs = peers.run_c(exe, [c], rtol, rtol * ATOL_RATIO, T)[0]
        return None, y, nimp, ok
    return run


def early_error(run, cases, refs, rtol):
    err = 0.0
    for c, ref in zip(cases, refs):
        _, y, _, ok = run(c, rtol, EARLY)
        if not ok:
            return math.inf
        err = max(err, float(np.max(np.abs(y - ref))))
    return err


def equal_accuracy_rtol(run, cases, refs, target):
    """The loosest rtol of LADDER whose early error is <= target (else the tightest), and its error."""
    for rt in LADDER:
        e = early_error(run, cases, refs, rt)
        if e <= target:
            return rt, e, True
    return LADDER[-1], e, False


def timed(fn):
    t = time.perf_counter()
    out = fn()
    return time.perf_counter() - t, out


# --- benchmark sections --------------------------------------------------------------------------
def bench_cases(rep, quick, exe):
    periods = 100 if quick else 400
    triples = CASES[::3] if quick else CASES
    cache = {}
    cases = [prepare(Params(d0=d0, rm=rm, chi=chi), "limit-cycle", periods, start_cache=cache) for d0, rm, chi in triples]
    refs = [OURS(c, 1e-14, EARLY)[1] for c in cases]
    refs_dp5 = [DP5(c, 1e-14, EARLY)[1] for c in cases]
    rep["ref_spread"] = max(float(np.max(np.abs(a - b))) for a, b in zip(refs, refs_dp5))
    err_ours = early_error(OURS, cases, refs, RTOL)
    methods = [dict(name="impactdamper DOP853 (default; 1 thread)", run=OURS, rtol=RTOL, err=err_ours, key="ours")]
    rt, e, ok = equal_accuracy_rtol(DP5, cases, refs, err_ours)
    methods.append(dict(name="impactdamper DP5(4) (previous default scheme)", run=DP5, rtol=RTOL,
                        err=early_error(DP5, cases, refs, RTOL), key="dp5"))
    methods.append(dict(name="impactdamper DP5(4) at equal accuracy", run=DP5, rtol=rt, err=e, key="dp5eq", reached=ok))
    if exe:
        crun = c_runner(exe)
        rt, e, ok = equal_accuracy_rtol(crun, cases, refs, err_ours)
        methods.append(dict(name="the DP5(4) scheme in C, gcc -O3", run=crun, rtol=rt, err=e, key="c", reached=ok))
    if peers.numbalsoda is not None:
        # the loop's chunk length: the fastest on TUNE_CASE (not one of the reported cases)
        tc = prepare(Params(d0=TUNE_CASE[0], rm=TUNE_CASE[1], chi=TUNE_CASE[2]), "limit-cycle", periods, start_cache=cache)
        nbl(0, 8)(tc, RTOL)
        tune = {ch: min(timed(lambda: nbl(0, ch)(tc, RTOL))[0] for _ in range(2)) for ch in CHUNKS}
        chunk = min(tune, key=tune.get)
        rep["chunk"] = chunk
        rt, e, ok = equal_accuracy_rtol(nbl(0, chunk), cases, refs, err_ours)
        methods.append(dict(name=f"numbalsoda DOP853 + numba event loop (chunk {chunk})", run=nbl(0, chunk), rtol=rt,
                            err=e, key="nbl", reached=ok))
        if not quick:
            rt, e, ok = equal_accuracy_rtol(nbl(1, chunk), cases, refs, err_ours)
            methods.append(dict(name=f"numbalsoda LSODA + numba event loop (chunk {chunk})", run=nbl(1, chunk), rtol=rt,
                                err=e, key="lsoda", reached=ok))
    if not quick:
        rt, e, ok = equal_accuracy_rtol(ivp, cases[:2], refs[:2], err_ours)
        methods.append(dict(name="solve_ivp DOP853 + terminal events (Python loop)", run=ivp, rtol=rt, err=e,
                            key="ivp", reached=ok, note="accuracy on the first two cases"))
    for m in methods:
        print(f"  {m['name']}: rtol {m['rtol']:g}, early error {m['err']:.1e}", file=sys.stderr)
        if m["key"] != "c":
            m["run"](cases[0], m["rtol"])  # compile outside the timing
    rounds = 2 if quick else 5
    best = {m["key"]: [math.inf] * len(cases) for m in methods}
    for r in range(rounds):
        for m in methods:
            if m["key"] == "c":
                rows = peers.run_c(exe, cases, m["rtol"], m["rtol"] * ATOL_RATIO)
                for i, row in enumerate(rows):
                    best["c"][i] = min(best["c"][i], row[4])
                continue
            for i, c in enumerate(cases):
                t, _ = timed(lambda: m["run"](c, m["rtol"]))
                best[m["key"]][i] = min(best[m["key"]][i], t)
        print(f"  round {r + 1}/{rounds} done", file=sys.stderr)
    for m in methods:
        m["ms"] = 1e3 * float(np.mean(best[m["key"]]))
        m["ratio"] = float(np.exp(np.mean(np.log(np.array(best[m["key"]]) / np.array(best["ours"])))))
        m.pop("run")
    rep["cases"] = dict(triples=triples, periods=periods, rounds=rounds, methods=methods)
    return cases


def bench_statistics(rep, quick, exe):
    periods = 100 if quick else 400
    cache = {}
    cases = [prepare(Params(d0=d0, rm=rm, chi=chi), "limit-cycle", periods, start_cache=cache) for d0, rm, chi in PERIODIC]
    chosen = {m["key"]: m["rtol"] for m in rep["cases"]["methods"]}
    chunk = rep.get("chunk", 8)
    runs = [("impactdamper DOP853", OURS, chosen["ours"]), ("impactdamper DP5(4)", DP5, chosen["dp5"])]
    if "c" in chosen:
        runs.append(("C DP5(4)", c_runner(exe), chosen["c"]))
    if "nbl" in chosen:
        runs.append(("numbalsoda DOP853 + loop", nbl(0, chunk), chosen["nbl"]))
    if "ivp" in chosen:
        runs.append(("solve_ivp DOP853 + events", ivp, chosen["ivp"]))

    def stats(x, c):
        tt = c.t0 + c.dt * np.arange(c.n)
        ok = np.isfinite(x)
        return 0.5 * (np.max(x[ok]) - np.min(x[ok])), dominant_frequency(tt[ok], x[ok])

    refs = [stats(OURS(c, 1e-12)[0], c) for c in cases]
    out = []
    for name, run, rt in runs:
        da = dom = 0.0
        for c, (a_ref, om_ref) in zip(cases, refs):
            if name.startswith("C "):
                amp = peers.run_c(exe, [c], rt, rt * ATOL_RATIO)[0][0]
                da = max(da, abs(amp - a_ref))
                dom = float("nan")
                continue
            a, om = stats(run(c, rt)[0], c)
            da, dom = max(da, abs(a - a_ref)), max(dom, abs(om - om_ref))
        out.append((name, rt, da, dom))
    rep["statistics"] = dict(periods=periods, rows=out)


def bench_threads(rep, quick):
    cache = {}
    base = [prepare(Params(d0=d0, rm=rm, chi=chi), "limit-cycle", 400, start_cache=cache) for d0, rm, chi in CASES]
    many = (base * 11)[:66]
    Y0 = np.array([c.y0 for c in many])
    modes = np.array([c.mode for c in many], dtype=np.int64)
    PAR = np.array([c.params.kernel_args for c in many])
    c0 = many[0]
    batch = (Y0, modes, PAR, c0.T, c0.t0, c0.dt, c0.n, RTOL, RTOL * ATOL_RATIO, c0.max_events, 1e-6)
    nmax = numba.config.NUMBA_NUM_THREADS
    integrate_many_serial(*batch)
    integrate_many(*batch)
    reps = 2 if quick else 5
    res = {}
    with numba.parallel_chunksize(1):
        t_serial, x_serial = min((timed(lambda: integrate_many_serial(*batch)) for _ in range(reps)), key=lambda p: p[0])
        identical = True
        for k in range(1, nmax + 1):
            numba.set_num_threads(k)
            t, x = min((timed(lambda: integrate_many(*batch)) for _ in range(reps)), key=lambda p: p[0])
            res[k] = t
            identical &= all(np.array_equal(a, b, equal_nan=True) for a, b in zip(x, x_serial))
        numba.set_num_threads(nmax)
    rep["threads"] = dict(n=len(many), serial=t_serial, parallel=res, identical=identical)


def bench_lanes(rep, quick):
    """The structure-of-arrays prototype (lanes.py; no events: rm = 0) against runtime/dop853.py's
    scalar loop on the same 48 cases, ns per case-step; and whether every lane ends bit for bit where
    the scalar run ends."""
    import lanes

    N = 48
    rng = np.random.default_rng(20261212)
    X0, V0 = rng.uniform(0.5, 3.0, N), rng.uniform(-1.0, 1.0, N)
    par = np.array([Params(d0=1.0, rm=0.0, chi=0.8, alpha=-0.04 * (1 + 0.2 * rng.uniform())).kernel_args
                    for _ in range(N)])
    T = (100 if quick else 400) * 2 * math.pi

    def scalar():
        return [dop853.integrate(np.array([X0[i], V0[i], 0.0, 0.0]), dop853.NO_DAMPER, T, T, 1.0, 1, par[i], RTOL,
                                 RTOL * ATOL_RATIO, dop853.MAX_STEP, 1, 10**8, 1e-6) for i in range(N)]

    def by_lanes(L):
        out = [lanes.integrate_lanes(X0[k:k + L], V0[k:k + L], par[k:k + L], T, RTOL, RTOL * ATOL_RATIO,
                                     dop853.MAX_STEP) for k in range(0, N, L)]
        return np.concatenate([o[0] for o in out]), np.concatenate([o[1] for o in out])

    widths = (1, 4, 8, 16)
    ref = scalar()
    steps = sum(o[9] for o in ref)
    identical = True
    for L in widths:
        x, v = by_lanes(L)
        identical &= all(o[5][0] == x[i] and o[5][1] == v[i] for i, o in enumerate(ref))
    best = {k: math.inf for k in ("scalar",) + widths}
    for _ in range(2 if quick else 5):  # interleaved rounds
        best["scalar"] = min(best["scalar"], timed(scalar)[0])
        for L in widths:
            best[L] = min(best[L], timed(lambda: by_lanes(L))[0])
    rep["lanes"] = dict(n=N, steps=steps, ns={k: t / steps * 1e9 for k, t in best.items()}, identical=identical)


def bench_grid(rep, quick):
    g = grid(list(np.round(np.arange(0.2, 2.4001, 0.05), 4)), [0.08, 0.10, 0.12, 0.15], [0.5, 0.6, 0.7, 0.8])
    sweep(g[:4], "numeric", periods=400)
    sweep(g[:4], "numeric", periods=400, integrator="dp5")
    reps = 1 if quick else 3
    t, rows = min((timed(lambda: sweep(g, "numeric", periods=400)) for _ in range(reps)), key=lambda p: p[0])
    t_dp5, _ = timed(lambda: sweep(g, "numeric", periods=400, integrator="dp5"))
    rep["grid"] = dict(n=len(g), t=t, t_dp5=t_dp5, ok=sum(r["status"] == "ok" for r in rows),
                       threads=numba.get_num_threads())


def bench_analytic(rep, quick):
    from impactdamper.runtime import analytic
    from impactdamper.runtime.analytic_batch import solve_continuation

    d0s = np.round(np.arange(1.0, 2.0, 0.001 if not quick else 0.01), 6)
    p0 = Params(d0=float(d0s[0]), rm=0.08, chi=0.8)
    s0 = analytic.solve(params=p0)

    def with_solve():
        g = (s0.a, s0.Omega, s0.tau1)
        out = []
        for d0 in d0s:
            s = analytic.solve(params=Params(d0=float(d0), rm=0.08, chi=0.8), guess=g)
            g = (s.a, s.Omega, s.tau1)
            out.append(s)
        return out

    with_solve()
    t_solve, sols = min((timed(with_solve) for _ in range(3)), key=lambda p: p[0])
    res = dict(n=len(d0s), t_solve=t_solve, ok_solve=sum(s.ok for s in sols))
    par = np.array([p0.with_(d0=float(d)).kernel_args for d in d0s])
    y0 = np.array([s0.a, s0.Omega, s0.tau1])
    solve_continuation(par, y0)
    t_c, (Y, ok) = min((timed(lambda: solve_continuation(par, y0)) for _ in range(5)), key=lambda p: p[0])
    res.update(t_cont=t_c, ok_cont=int(np.sum(ok)),
               max_da=max(abs(Y[i, 0] - s.a) for i, s in enumerate(sols) if s.ok and ok[i]))
    rep["analytic"] = res


def bench_startup(rep, quick):
    exe = str(Path(sys.executable).parent / "impactdamper")
    cmds = {"solve": [exe, "solve", "--d0", "1.0", "--rm", "0.08", "--chi", "0.8", "--json"],
            "simulate": [exe, "simulate", "--d0", "1.0", "--rm", "0.08", "--chi", "0.8", "--periods", "50", "--json"]}
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=tmp)
        for name, cmd in cmds.items():
            cold, _ = timed(lambda: subprocess.run(cmd, env=env, check=True, capture_output=True))
            warm = min(timed(lambda: subprocess.run(cmd, env=env, check=True, capture_output=True))[0]
                       for _ in range(2 if quick else 5))
            out[name] = (cold, warm)
    base = min(timed(lambda: subprocess.run([sys.executable, "-c", "import numba"], check=True))[0] for _ in range(3))
    rep["startup"] = dict(cmds=out, numba_import=base)


# --- report ----------------------------------------------------------------------------------------
def render(rep, quick):
    m0 = rep["machine"]
    cs = rep["cases"]
    L = ["# Benchmark results", "",
         f"Generated by `make bench` (benchmarks/bench.py{' --quick' if quick else ''}) on "
         f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}.", "",
         f"Machine: {m0['text']}. Load average (1 min) {m0['load']:.1f} at the start, {rep['load_end']:.1f} at the end: "
         "other jobs shared the cores, so absolute times are from a loaded machine; ratios come from one run, "
         "interleaved, minimum of equal repeats.", "",
         f"## Per case: {len(cs['triples'])} cases (d0, rm, chi) = " + ", ".join(str(t) for t in cs["triples"])
         + f", {cs['periods']} natural periods, same start, 1 thread", "",
         f"Time: mean over the cases of the minimum over {cs['rounds']} interleaved rounds; compile excluded. "
         f"'time / ours' is the geometric mean over the cases of the per-case ratio. Accuracy: max over the cases of "
         f"max |state - reference| (all four components) at tau = 3 natural periods; reference: the project's DOP853 "
         f"at rtol 1e-14 (it differs from DP5(4) at rtol 1e-14 by {rep['ref_spread']:.1e}). Each peer runs at the "
         "loosest rtol of " + ", ".join(f"{v:g}" for v in LADDER) + " that is as accurate as the project's default "
         f"(atol = rtol / {1 / ATOL_RATIO:g} throughout).", "",
         "| method | rtol | error at tau = 6 pi | ms per case | time / ours |", "| --- | --- | --- | --- | --- |"]
    for m in cs["methods"]:
        flag = "" if m.get("reached", True) else " (not as accurate at any rtol tried)"
        note = f" ({m['note']})" if m.get("note") else ""
        ratio = "1" if m["key"] == "ours" else f"**{m['ratio']:.2f}**"
        L.append(f"| {m['name']}{note} | {m['rtol']:g}{flag} | {m['err']:.1e} | {m['ms']:.2f} | {ratio} |")
    st = rep["statistics"]
    L += ["", f"## Long-run statistics: periodic cases {', '.join(str(p) for p in PERIODIC)}, {st['periods']} periods", "",
          "Each method at its rtol from the table above; max over the cases of the difference from the project's "
          "DOP853 at rtol 1e-12 in the amplitude (half peak-to-peak of x1 over the last quarter) and the frequency "
          "(interpolated spectral peak). The C program reports the amplitude only.", "",
          "| method | rtol | max amplitude diff | max Omega diff |", "| --- | --- | --- | --- |"]
    for name, rt, da, dom in st["rows"]:
        L.append(f"| {name} | {rt:g} | {da:.1e} | {dom:.1e} |")
    th = rep["threads"]
    L += ["", f"## Threads ({th['n']} cases: the six above, 11 times; 400 periods; DOP853)", "",
          "| threads | total | per case | speed-up over the serial build |", "| --- | --- | --- | --- |",
          f"| serial build | {th['serial']:.3f} s | {th['serial'] / th['n'] * 1e3:.2f} ms | 1 |"]
    for k, t in th["parallel"].items():
        L.append(f"| {k} (prange) | {t:.3f} s | {t / th['n'] * 1e3:.2f} ms | {th['serial'] / t:.2f} |")
    L += ["", f"Rows identical (bit for bit, all samples and events) whatever the thread count: "
              f"**{'yes' if th['identical'] else 'NO'}**."]
    ln = rep["lanes"]
    L += ["", f"## Lanes of cases: a structure-of-arrays prototype ({ln['n']} cases without a damper, 400 periods)", "",
          "benchmarks/lanes.py advances L cases together, each stage a loop over the lanes, per-lane step sizes and "
          "masks; it has no event handling, so it measures the step loop alone (the part lanes could speed up) "
          "against the scalar DOP853 loop on the same cases. Every lane ends bit for bit where the scalar run ends: "
          f"**{'yes' if ln['identical'] else 'NO'}**.", "",
          "| | ns per case-step | speed-up |", "| --- | --- | --- |",
          f"| scalar (runtime/dop853.py) | {ln['ns']['scalar']:.0f} | 1 |"]
    for k, v in ln["ns"].items():
        if k != "scalar":
            L.append(f"| lane width {k} | {v:.0f} | {ln['ns']['scalar'] / v:.2f} |")
    g = rep["grid"]
    L += ["", f"## The paper's grid (4 chi x 4 rm x 45 d0 = {g['n']} cases, 400 periods, `sweep`, {g['threads']} threads)", "",
          f"DOP853: **{g['t']:.2f} s** (min of {1 if quick else 3}); DP5(4): {g['t_dp5']:.2f} s (one run). {g['ok']} of "
          f"{g['n']} cases ended with status ok (the rest hit the impact-count safety limit and say so)."]
    a = rep["analytic"]
    L += ["", f"## Analytic solves ({a['n']} values of d0 along 1.0-2.0, rm 0.08, chi 0.8, each from the previous solution)", "",
          "| | time | solves per second | valid |", "| --- | --- | --- | --- |",
          f"| `solve(..., guess=...)` (Python: Solution, validity checks) | {a['t_solve'] * 1e3:.1f} ms | "
          f"{a['n'] / a['t_solve']:.0f} | {a['ok_solve']}/{a['n']} |"]
    L += [f"| `analytic_batch.solve_continuation` (compiled Newton and checks, one call) | {a['t_cont'] * 1e3:.2f} ms | "
          f"**{a['n'] / a['t_cont']:.0f}** | {a['ok_cont']}/{a['n']} |", "",
          f"Both agree: max |a difference| = {a['max_da']:.1e}."]
    s = rep["startup"]
    L += ["", "## CLI start-up (a fresh process; cold: empty numba cache; warm: min of repeats)", "",
          "| command | cold | warm |", "| --- | --- | --- |"]
    for name, (cold, warm) in s["cmds"].items():
        L.append(f"| `impactdamper {name} --d0 1.0 --rm 0.08 --chi 0.8{' --periods 50' if name == 'simulate' else ''} "
                 f"--json` | {cold:.2f} s | {warm:.2f} s |")
    L += ["", f"For scale: `python -c 'import numba'` alone takes {s['numba_import']:.2f} s here.", ""]
    if peers.numbalsoda is None:
        L += ["numbalsoda is not installed here (`pip install numbalsoda`; it builds with gfortran): its rows are missing.", ""]
    ms = {m["key"]: m for m in cs["methods"]}
    tg = []
    if "nbl" in ms:
        tg.append((">= 3x faster per case than numbalsoda DOP853 + events at equal accuracy, 1 thread",
                   ms["nbl"]["ratio"] >= 3, f"{ms['nbl']['ratio']:.2f}x"))
    if "c" in ms:
        tg.append(("faster than the C build of the DP5(4) scheme", ms["c"]["ratio"] > 1, f"{ms['c']['ratio']:.2f}x"))
    tg.append(("paper's grid < 1.5 s", g["t"] < 1.5, f"{g['t']:.2f} s"))
    tg.append((">= 50,000 warm analytic solves per second", a["n"] / a["t_cont"] >= 5e4, f"{a['n'] / a['t_cont']:.0f}/s"))
    tg.append(("warm `impactdamper solve --json` < 0.5 s", s["cmds"]["solve"][1] < 0.5, f"{s['cmds']['solve'][1]:.2f} s"))
    tg.append(("rows identical whatever the thread count", th["identical"], "bit for bit"))
    L += ["## Targets", ""] + [f"- {'met' if ok else 'NOT met'}: {name} ({val})" for name, ok, val in tg] + [""]
    return "\n".join(L)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=str(HERE / "RESULTS.md"))
    ap.add_argument("--quick", action="store_true", help="a short check that everything runs (numbers not for the README)")
    args = ap.parse_args()
    rep = {"machine": machine()}
    print("machine:", rep["machine"]["text"], file=sys.stderr)
    with tempfile.TemporaryDirectory() as tmp:
        exe = peers.build_c(Path(tmp))
        print("per case ...", file=sys.stderr)
        bench_cases(rep, args.quick, exe)
        print("statistics ...", file=sys.stderr)
        bench_statistics(rep, args.quick, exe)
    print("threads ...", file=sys.stderr)
    bench_threads(rep, args.quick)
    print("lanes ...", file=sys.stderr)
    bench_lanes(rep, args.quick)
    print("grid ...", file=sys.stderr)
    bench_grid(rep, args.quick)
    print("analytic ...", file=sys.stderr)
    bench_analytic(rep, args.quick)
    print("start-up ...", file=sys.stderr)
    bench_startup(rep, args.quick)
    rep["load_end"] = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    text = render(rep, args.quick)
    Path(args.out).write_text(text)
    # the same numbers as JSON, for the README's markers (scripts/readme_numbers.py)
    rep["quick"] = args.quick
    Path(args.out).with_suffix(".json").write_text(json.dumps(rep, indent=1, default=_plain) + "\n")
    print(text)


def _plain(v):
    """numpy scalars and arrays, tuples as JSON."""
    return v.tolist() if hasattr(v, "tolist") else str(v)


if __name__ == "__main__":
    main()
