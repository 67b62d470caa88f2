"""Direct simulation of the oscillator with an impact damper, and steady-state measures.

Non-dimensional throughout. `simulate` runs the integrator from a start state and measures the
last part of the run (after the transient): amplitude (half peak-to-peak of x1), a1 (first
harmonic), Omega (interpolated spectral peak), mean, impacts per cycle and the impact pattern.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from . import dop853
from . import integrator as ig
from .analytic import limit_cycle
from .params import InputError, Params

SAMPLES_PER_PERIOD = 64  # of the natural period 2 pi: resolves the harmonics that matter
NOT_REPEATING = "not repeating"  # the walls hit show no repeating block (what the motion is: lyapunov.py)
# integrate(...) of each scheme and the largest step it is given (DP5's 0.1 is its long-standing
# setting; DOP853's steps are set by the tolerance, the cap only keeps >= 12 steps per period)
INTEGRATORS = {"dop853": (dop853.integrate, dop853.MAX_STEP), "dp5": (ig.integrate, 0.1)}
DEFAULT_INTEGRATOR = "dop853"  # faster at equal accuracy: benchmarks/RESULTS.md


def integrator_for(name):
    """(integrate, max_step) for 'dop853' or 'dp5'."""
    if name not in INTEGRATORS:
        raise InputError(f"--integrator must be one of {', '.join(INTEGRATORS)}, got {name!r}")
    return INTEGRATORS[name]


@dataclass
class SimResult:
    amplitude: float
    a1: float
    Omega: float
    mean: float
    impacts_per_cycle: float
    pattern: str
    Ac_over_Au: float
    status: str
    n_impacts: int
    periods: float
    measured_from: float
    params: dict
    start: str
    steps: int
    time: np.ndarray | None = field(default=None, repr=False)
    x1: np.ndarray | None = field(default=None, repr=False)
    impact_times: np.ndarray | None = field(default=None, repr=False)
    impact_walls: np.ndarray | None = field(default=None, repr=False)
    final: tuple | None = field(default=None, repr=False)  # (state, mode) at the end of the run
    impact_speed_max: float | None = None  # largest closing speed at an impact in the measured window (x0 omega)

    def as_dict(self, series=False):
        d = {k: v for k, v in asdict(self).items()
             if not isinstance(v, np.ndarray) and v is not None and k != "final"}
        if series:
            d["time"] = self.time.tolist()
            d["x1"] = self.x1.tolist()
            f, p = power_spectrum(self.time, self.x1)
            d["spectrum"] = {"Omega": f.tolist(), "power": p.tolist()}
        return d


def power_spectrum(t, x):
    """One-sided power spectrum of x - mean with a Hann window; frequencies in rad per unit tau."""
    x = np.asarray(x) - np.mean(x)
    w = np.hanning(len(x))
    X = np.fft.rfft(x * w)
    freq = 2 * np.pi * np.fft.rfftfreq(len(x), t[1] - t[0])
    return freq, (np.abs(X) ** 2) / np.sum(w**2)


def dominant_frequency(t, x):
    """Spectral peak, refined by a parabola through the log-power at the peak and its neighbours."""
    freq, p = power_spectrum(t, x)
    i = int(np.argmax(p[1:]) + 1)
    if 1 <= i < len(p) - 1 and np.all(p[i - 1:i + 2] > 0):
        lm, l0, lp = np.log(p[i - 1:i + 2])
        denom = lm - 2 * l0 + lp
        shift = 0.5 * (lm - lp) / denom if denom != 0 else 0.0
        return float(freq[i] + shift * (freq[1] - freq[0]))
    return float(freq[i])


def first_harmonic(t, x, Omega):
    """Amplitude of the Omega component by least squares on [1, cos, sin]."""
    M = np.column_stack([np.ones_like(t), np.cos(Omega * t), np.sin(Omega * t)])
    c, *_ = np.linalg.lstsq(M, x, rcond=None)
    return float(math.hypot(c[1], c[2]))


def impact_pattern(walls) -> str:
    """The shortest repeating block of the wall sequence (R/L), from the end of the run."""
    s = ig.impact_letters(walls).replace("?", "")
    if not s:
        return ""
    tail = s[-min(len(s), 60):]
    for n in range(1, len(tail) // 2 + 1):
        if all(tail[i] == tail[i % n] for i in range(len(tail))):
            block = tail[:n]
            # canonical rotation: start with R where possible
            rots = [block[i:] + block[:i] for i in range(n)]
            return min(rots, key=lambda b: (b[0] != "R", b))
    return NOT_REPEATING


def start_state(start, params: Params, settle_periods=150):
    """(state, label) for 'limit-cycle', 'rest' or an explicit 'x1,y1,x2,y2'."""
    if isinstance(start, str) and start == "rest":
        # primary displaced by 0.01 x0, all at rest: the oscillation builds up as in the experiment
        return np.array([0.01, 0.0, 0.01, 0.0]), "rest"
    if isinstance(start, str) and start == "limit-cycle":
        # the fully grown uncontrolled oscillation (simulated, not the averaged one), then the
        # secondary is released at rest, centred between the walls
        A1 = limit_cycle(params)["A1"]
        par = np.array(params.with_(rm=0.0).kernel_args, float)
        T = settle_periods * 2 * math.pi
        out = ig.integrate(np.array([A1, 0.0, 0.0, 0.0]), ig.NO_DAMPER, T, 0.0, 1.0, 1, par,
                           1e-10, 1e-12, 0.1, 1, 10**7, 0.0)
        y = out[5].copy()
        y[2], y[3] = y[0], 0.0
        return y, "limit-cycle"
    try:
        vals = [float(v) for v in (start.split(",") if isinstance(start, str) else start)]
    except ValueError:
        vals = []
    if len(vals) != 4 or not all(math.isfinite(v) for v in vals):
        raise InputError(f"--start must be 'limit-cycle', 'rest' or four numbers x1,y1,x2,y2; got {start!r}")
    y = np.array(vals)
    if params.rm > 0 and abs(y[0] - y[2]) > params.d0:
        raise InputError(f"start state puts the secondary outside the walls: |x1 - x2| = {abs(y[0] - y[2]):.4g} > d0 = {params.d0}")
    return y, "explicit"


@dataclass
class Case:
    """One integration to run: what `simulate` and the sweeps hand to the integrator."""

    params: Params
    y0: np.ndarray
    mode: int
    start: str
    T: float  # end time (tau)
    t0: float  # first sample of the measured window
    dt: float
    n: int  # samples in the measured window
    max_events: int
    periods: float


def prepare(params: Params, start="limit-cycle", periods=400, measure_fraction=0.25, max_events=None,
            start_cache=None) -> Case:
    """The case for `periods` natural periods (2 pi each) with the last `measure_fraction` measured.

    start_cache: dict reused across calls, so the grown uncontrolled oscillation that the
    'limit-cycle' start needs is integrated once per friction law (sweeps)."""
    if not periods > 0:
        raise InputError(f"--periods must be > 0, got {periods}")
    if not 0 < measure_fraction <= 1:
        raise InputError(f"measure fraction must be in (0, 1], got {measure_fraction}")
    key = (start, params.friction) if isinstance(start, str) else None
    if start_cache is not None and key in start_cache:
        y0, label = start_cache[key]
        y0 = y0.copy()
    else:
        y0, label = start_state(start, params)
        if start_cache is not None and key is not None:
            start_cache[key] = (y0.copy(), label)
    T = periods * 2 * math.pi
    t0 = T * (1 - measure_fraction)
    dt = 2 * math.pi / SAMPLES_PER_PERIOD
    n = int(math.floor((T - t0) / dt)) + 1
    if max_events is None:
        max_events = int(50 * periods + 1000)
    return Case(params, y0, ig.NO_DAMPER if params.rm == 0 else ig.FREE, label, T, t0, dt, n, max_events, periods)


def measure(case: Case, x, ev_t, ev_w, nev, status, steps, keep_series=False, n_window_impacts=None) -> SimResult:
    """Steady-state measures from the measured window's samples of x1 and the impacts.

    n_window_impacts: the number of impacts in the window when ev_t, ev_w hold only its last
    events (the sweep keeps a bounded tail); impacts per cycle then come from that count."""
    params = case.params
    tt = case.t0 + case.dt * np.arange(case.n)
    ok = ~np.isnan(x)
    tt, x = tt[ok], x[ok]
    A1 = limit_cycle(params)["A1"]
    if len(x) < 16:
        nan = float("nan")
        return SimResult(nan, nan, nan, nan, nan, "", nan, ig.STATUS_TEXT[status], int(nev), case.periods, case.t0,
                         params.as_dict(), case.start, int(steps))
    amplitude = 0.5 * float(x.max() - x.min())
    Om = dominant_frequency(tt, x)
    win = (ev_t >= tt[0]) & (np.abs(ev_w) == 1)
    cycles = (tt[-1] - tt[0]) * Om / (2 * math.pi)
    n_win = np.count_nonzero(win) if n_window_impacts is None else int(n_window_impacts)
    ipc = float(n_win / cycles) if cycles > 0 else float("nan")
    return SimResult(
        amplitude=amplitude, a1=first_harmonic(tt, x, Om), Omega=Om, mean=float(np.mean(x)),
        impacts_per_cycle=ipc, pattern=impact_pattern(ev_w[win]), Ac_over_Au=amplitude / A1,
        status=ig.STATUS_TEXT[status], n_impacts=int(nev), periods=case.periods,
        measured_from=case.t0, params=params.as_dict(), start=case.start, steps=int(steps),
        time=tt if keep_series else None, x1=x if keep_series else None,
        impact_times=ev_t if keep_series else None, impact_walls=ev_w if keep_series else None,
    )


def simulate(params: Params, start="limit-cycle", periods=400, measure_fraction=0.25, rtol=1e-9, atol=1e-11,
             max_events=None, keep_series=False, chatter_speed=1e-6, integrator=DEFAULT_INTEGRATOR) -> SimResult:
    """Integrate `periods` natural periods (2 pi each) and measure the last `measure_fraction`.

    integrator: 'dop853' (default) or 'dp5' (Dormand-Prince 5(4), the earlier scheme).

    chatter_speed: relative speed after an impact below which the secondary is taken to ride on
    the wall (units x0 omega; well above the integrator's velocity noise of about rtol)."""
    run, max_step = integrator_for(integrator)
    c = prepare(params, start, periods, measure_fraction, max_events)
    samples, ev_t, ev_w, ev_v, nev, y, mode_end, t_end, status, steps = run(
        c.y0, c.mode, c.T, c.t0, c.dt, c.n, np.array(params.kernel_args, float), rtol, atol, max_step, c.max_events,
        10**8, chatter_speed)
    n_impacts = int(np.count_nonzero(np.abs(ev_w) == 1))
    r = measure(c, samples[:, 0], ev_t, ev_w, n_impacts, status, steps, keep_series)
    r.final = (y.copy(), int(mode_end))
    win = (ev_t >= c.t0) & (np.abs(ev_w) == 1)
    r.impact_speed_max = float(np.max(np.abs(ev_v[win]))) if win.any() else None
    return r


def attractors(params: Params, n_starts: int, periods=400, seed=0, progress=None) -> list:
    """Simulate from `n_starts` starts ('limit-cycle', 'rest', then seeded random states) and
    group the steady states by what they are (lyapunov.py): periodic motions are the same
    attractor when their post-impact section states coincide, others when their class, pattern
    and amplitude (to 1 % of A1) agree. Each group carries its class and lambda_max."""
    from .lyapunov import motion_from

    if n_starts < 1:
        raise InputError(f"--starts must be >= 1, got {n_starts}")
    A1 = limit_cycle(params)["A1"]
    rng = np.random.default_rng(seed)
    starts = ["limit-cycle", "rest"][:n_starts]
    while len(starts) < n_starts:
        x1, y1 = rng.uniform(-A1, A1, 2)
        x2 = x1 + rng.uniform(-params.d0, params.d0) if params.rm > 0 else x1
        starts.append([x1, y1, x2, 0.0])
    groups = []
    for i, st in enumerate(starts):
        r = simulate(params, start=st, periods=periods)
        label = st if isinstance(st, str) else ",".join(f"{v:.4g}" for v in st)
        m = motion_from(params, *r.final, periods=300) if r.final is not None and r.status == "ok" else None
        cls = m.cls if m is not None else "not classified"
        sec = m.section_states[-12:, :3] if m is not None and m.section_states is not None else np.empty((0, 3))
        for g in groups:
            if g["class"] != cls:
                continue
            if cls == "periodic" and len(sec) and len(g["_section"]):
                d = min(float(np.min(np.linalg.norm(g["_section"] - s_, axis=1))) for s_ in sec[-3:])
                same = d < 1e-4 * A1
            else:
                same = g["pattern"] == r.pattern and abs(g["amplitude"] - r.amplitude) < 0.01 * A1
            if same:
                g["starts"].append(label)
                break
        else:
            groups.append({"amplitude": r.amplitude, "Ac_over_Au": r.Ac_over_Au, "Omega": r.Omega,
                           "pattern": r.pattern, "impacts_per_cycle": r.impacts_per_cycle, "status": r.status,
                           "class": cls, "lyapunov": m.lyapunov if m is not None else float("nan"),
                           "ci": m.ci if m is not None else [float("nan")] * 2, "starts": [label], "_section": sec})
        if progress:
            progress(i + 1)
    for g in groups:
        del g["_section"]
    return groups
