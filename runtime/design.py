"""Which damper to fit: secondary mass, clearance and material, judged by simulation under uncertainty.

A design is (rm, d0, material). It is judged by the event-driven simulator (the sweep engine) over
samples of what the designer cannot control: the restitution of the material (a distribution), the
friction law (each coefficient off by up to +-`friction_rel`), and the start (from rest, or the
damper engaged on the running limit cycle). The objective is a high quantile (default 95 %) of
the steady amplitude relative to the uncontrolled amplitude A_u (simulated, nominal friction: the
paper's A_c/A_u), so a design
that works from one start or at one chi only does not win.

Common random numbers: every design sees the same samples (the same standard-normal draw of chi,
the same friction multipliers, the same start), so differences between designs are not sampling
noise. The analytic solution plays no part in the choice; it only gives the paper's own pick
(`paper_design`), which the result is compared with.

Units: inside, everything is non-dimensional (rm = m/M, d0 = d/(2 x0), amplitudes in x0, impact
speeds in x0 omega); `Problem.rig` converts at the boundary (kg, mm, m/s, impacts per second).
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from .analytic import solve_all
from .params import FRICTION, PAPER_ALPHA, PAPER_BETA, PAPER_GAMMA, PAPER_RIG, InputError, Params, Rig
from .simulate import simulate, start_state
from .sweep import sweep

STARTS = ("rest", "limit-cycle")
CHI_MIN = 0.05  # restitution draws are clipped to [CHI_MIN, 1]; the count of clipped draws is reported


@dataclass(frozen=True)
class Material:
    """A contact pair and the restitution a designer should expect of it (mean, standard deviation)."""

    name: str
    chi_mean: float
    chi_sd: float

    def __post_init__(self):
        if not (0 < self.chi_mean <= 1) or not (0 <= self.chi_sd < 0.5):
            raise InputError(f"material {self.name!r}: need 0 < chi mean <= 1 and 0 <= sd < 0.5, "
                             f"got {self.chi_mean}, {self.chi_sd}")


# The examples of the issue and the paper's section 6 (steel-steel is its chi = 0.7 case).
DEFAULT_MATERIALS = (Material("steel-steel", 0.7, 0.05), Material("aluminium-aluminium", 0.6, 0.05))


@dataclass(frozen=True)
class Problem:
    """What the designer states. rm and d0 ranges are non-dimensional (the CLI converts kg and m)."""

    rm_range: tuple = (0.05, 0.2)
    d0_range: tuple = (0.2, 2.4)
    materials: tuple = DEFAULT_MATERIALS
    friction: dict = field(default_factory=lambda: dict(alpha=PAPER_ALPHA, beta=PAPER_BETA, gamma=PAPER_GAMMA))
    friction_rel: float = 0.10
    starts: tuple = STARTS
    quantile: float = 0.95
    max_impact_speed: float | None = None  # x0 omega units, on the same quantile
    max_impacts_per_tau: float | None = None  # impacts per unit tau, on the same quantile
    periods: float = 400.0
    rig: Rig = PAPER_RIG

    def __post_init__(self):
        if not 0 < self.quantile < 1:
            raise InputError(f"--quantile must be in (0, 1), got {self.quantile}")
        if not 0 <= self.friction_rel < 1:
            raise InputError(f"--friction-uncertainty must be in [0, 1), got {self.friction_rel}")
        for name, (lo, hi) in (("rm", self.rm_range), ("d0", self.d0_range)):
            if not 0 < lo <= hi:
                raise InputError(f"{name} range must satisfy 0 < low <= high, got {lo}:{hi}")
        bad = [s for s in self.starts if s not in STARTS]
        if bad or not self.starts:
            raise InputError(f"--starts must be a list of {', '.join(STARTS)}, got {','.join(self.starts)}")
        Params(**self.friction)  # alpha < 0 < gamma

    @property
    def A_u(self):
        """The amplitude scale: the uncontrolled steady amplitude of the nominal friction, simulated (eq. (11)'s
        A1 is close for the paper's friction but not for strongly nonlinear identified laws)."""
        return uncontrolled_amplitude(tuple(self.friction[k] for k in FRICTION), self.periods)

    def default_d0_range(self):
        """Half clearances from 0.08 to 1 uncontrolled amplitude (the paper's 0.2-2.4 on its rig)."""
        return (round(0.08 * self.A_u, 6), round(self.A_u, 6))


@lru_cache(maxsize=16)
def uncontrolled_amplitude(friction: tuple, periods: float) -> float:
    """Steady amplitude of the oscillator without damper (alpha, beta, gamma), from the limit-cycle start."""
    alpha, beta, gamma = friction
    r = simulate(Params(rm=0.0, alpha=alpha, beta=beta, gamma=gamma), start="limit-cycle", periods=periods)
    if r.status != "ok" or not math.isfinite(r.amplitude):
        raise InputError(f"the uncontrolled oscillator does not settle with this friction ({r.status})")
    return r.amplitude


@dataclass(frozen=True)
class Design:
    rm: float
    d0: float
    material: str

    @property
    def key(self):
        """What identifies a design in the evaluations and the store (rounded against float noise)."""
        return (self.material, round(self.rm, 10), round(self.d0, 10))


@dataclass
class Samples:
    """Common random numbers: sample j is the same for every design."""

    chi_z: np.ndarray  # standard-normal draws: chi = clip(mean + sd z, CHI_MIN, 1)
    friction_scale: np.ndarray  # (n, 3) multipliers of alpha, beta, gamma
    start: list  # 'rest' or 'limit-cycle', equal shares
    start_state: list = field(default_factory=list)  # the state each start means for that friction

    def __len__(self):
        return len(self.chi_z)


def draw_samples(problem: Problem, n: int, seed: int) -> Samples:
    if n < len(problem.starts):
        raise InputError(f"--samples must be at least the number of starts ({len(problem.starts)}), got {n}")
    rng = np.random.default_rng(seed)
    z = rng.standard_normal(n)
    scale = 1.0 + problem.friction_rel * rng.uniform(-1.0, 1.0, (n, 3))
    start = [problem.starts[j % len(problem.starts)] for j in range(n)]
    s = Samples(z, scale, start)
    s.start_state = [start_state(st, Params(**_sample_friction(problem, s, j)))[0].tolist()
                     for j, st in enumerate(start)]
    return s


def _sample_friction(problem, samples, j):
    return {k: problem.friction[k] * samples.friction_scale[j, i] for i, k in enumerate(FRICTION)}


def _chi(material: Material, z):
    return float(min(1.0, max(CHI_MIN, material.chi_mean + material.chi_sd * z)))


def cases_of(design: Design, problem: Problem, samples: Samples) -> list:
    mat = _material(problem, design.material)
    return [dict(d0=design.d0, rm=design.rm, chi=_chi(mat, samples.chi_z[j]), start=samples.start_state[j],
                 **_sample_friction(problem, samples, j)) for j in range(len(samples))]


def _material(problem, name):
    for m in problem.materials:
        if m.name == name:
            return m
    raise InputError(f"unknown material {name!r}")


@dataclass
class Evaluation:
    """One design over all samples: per-sample measures and the quantile summaries."""

    design: Design
    amplitude: np.ndarray  # steady amplitude / A_u, per sample; nan where the run failed
    impact_speed: np.ndarray  # largest closing speed at impact (x0 omega), per sample
    impacts_per_tau: np.ndarray
    chi: np.ndarray
    start: list
    status: list

    def q(self, values, quantile):
        """Quantile with failed runs counted as worst (+inf)."""
        v = np.where(np.isfinite(values), values, np.inf)
        return float(np.quantile(v, quantile, method="higher"))

    def summary(self, problem: Problem) -> dict:
        q = problem.quantile
        amp_q = self.q(self.amplitude, q)
        spd_q = self.q(self.impact_speed, q)
        rate_q = self.q(self.impacts_per_tau, q)
        feasible = math.isfinite(amp_q)
        if problem.max_impact_speed is not None and not spd_q <= problem.max_impact_speed:
            feasible = False
        if problem.max_impacts_per_tau is not None and not rate_q <= problem.max_impacts_per_tau:
            feasible = False
        return dict(material=self.design.material, rm=self.design.rm, d0=self.design.d0,
                    amplitude_q=amp_q, amplitude_median=float(np.nanmedian(self.amplitude)),
                    impact_speed_q=spd_q, impacts_per_tau_q=rate_q, failed=int(np.count_nonzero(~np.isfinite(self.amplitude))),
                    feasible=feasible)


def _evaluate_now(designs, problem: Problem, samples: Samples, progress, backend, scheduler) -> list:
    n = len(samples)
    cases = [c for d in designs for c in cases_of(d, problem, samples)]
    rows = sweep(cases, "numeric", friction=problem.friction, periods=problem.periods, backend=backend,
                 scheduler=scheduler, progress=progress)
    A_u = problem.A_u
    out = []
    for i, d in enumerate(designs):
        rs = rows[i * n:(i + 1) * n]
        ok = [r["status"] == "ok" and r["amplitude"] != "" for r in rs]
        amp = np.array([float(r["amplitude"]) / A_u if g else np.nan for r, g in zip(rs, ok)])
        spd = np.array([float(r["impact_speed_max"]) if g and r["impact_speed_max"] != "" else (0.0 if g else np.nan)
                        for r, g in zip(rs, ok)])
        ipc = np.array([float(r["impacts_per_cycle"]) * float(r["Omega"]) / (2 * math.pi) if g else np.nan
                        for r, g in zip(rs, ok)])
        out.append(Evaluation(d, amp, spd, ipc, np.array([c["chi"] for c in cases[i * n:(i + 1) * n]]),
                              list(samples.start), [r["status"] for r in rs]))
    return out


def evaluate(designs, problem: Problem, samples: Samples, progress=None, backend="local", scheduler=None,
             store=None, batch=8) -> list:
    """Simulate every design over every sample and summarize each. With a `store`, designs it
    already holds are not simulated again and new ones are added batch by batch (resumable)."""
    designs = list(designs)
    done = {} if store is None else {d.key: e for d in designs if (e := store.get(d)) is not None}
    todo = [d for d in designs if d.key not in done]
    total = len(todo) * len(samples)
    size = batch if store is not None else max(len(todo), 1)  # without a store nothing is saved between batches
    for b in range(0, len(todo), size):
        chunk = todo[b:b + size]
        prog = None if progress is None else (lambda k, _n, b=b: progress(b * len(samples) + k, total))
        for e in _evaluate_now(chunk, problem, samples, prog, backend, scheduler):
            done[e.design.key] = e
            if store is not None:
                store.put(e)
    return [done[d.key] for d in designs]


def _grid(lo, hi, n):
    return [lo] if n <= 1 or hi == lo else [float(v) for v in np.linspace(lo, hi, n)]


def optimise(problem: Problem, samples: Samples, n_rm=5, n_d0=9, levels=2, keep=3, progress=None, backend="local",
             scheduler=None, log=lambda m: None, store=None) -> dict:
    """A coarse global grid per material, then `levels` refinements: around the `keep` best feasible
    designs of each material, the neighbours at half the previous spacing (where the objective is low;
    the neighbours are where it is steep). Returns every evaluation and the winner."""
    (rlo, rhi), (dlo, dhi) = problem.rm_range, problem.d0_range
    designs = [Design(rm, d0, m.name) for m in problem.materials
               for rm, d0 in itertools.product(_grid(rlo, rhi, n_rm), _grid(dlo, dhi, n_d0))]
    evals = {}

    def run(ds, label):
        ds = list({d.key: d for d in ds if d.key not in evals}.values())  # neighbours shared by two designs once
        if not ds:
            return
        held = sum(store is not None and store.get(d) is not None for d in ds)
        log(f"{label}: {len(ds)} designs x {len(samples)} samples = {len(ds) * len(samples)} simulations"
            + (f" ({held} designs from an earlier run)" if held else ""))
        for e in evaluate(ds, problem, samples, progress=progress and progress(label), backend=backend,
                          scheduler=scheduler, store=store):
            evals[e.design.key] = e

    run(designs, "coarse pass")
    drm = (rhi - rlo) / max(n_rm - 1, 1)
    dd0 = (dhi - dlo) / max(n_d0 - 1, 1)
    for level in range(levels):
        drm, dd0 = drm / 2, dd0 / 2
        new = []
        for m in problem.materials:
            ranked = sorted((e for e in evals.values() if e.design.material == m.name and e.summary(problem)["feasible"]),
                            key=lambda e: e.summary(problem)["amplitude_q"])
            for e in ranked[:keep]:
                for a, b in itertools.product((-1, 0, 1), repeat=2):
                    rm, d0 = e.design.rm + a * drm, e.design.d0 + b * dd0
                    if rlo - 1e-12 <= rm <= rhi + 1e-12 and dlo - 1e-12 <= d0 <= dhi + 1e-12:
                        new.append(Design(round(rm, 10), round(d0, 10), m.name))
        run(new, f"refinement {level + 1} (spacing rm {drm:.4g}, d0 {dd0:.4g})")
    summaries = [e.summary(problem) for e in evals.values()]
    feasible = [s for s in summaries if s["feasible"]]
    if not feasible:
        raise InputError("no design meets the constraints over the samples; relax --max-impact-speed / "
                         "--max-impacts-per-s or widen the ranges")
    best = min(feasible, key=lambda s: (s["amplitude_q"], s["rm"]))
    return dict(evaluations=evals, summaries=summaries, best=best, spacing=dict(rm=drm, d0=dd0))


def pareto_front(summaries, rig: Rig | None = None):
    """Feasible designs not beaten on both the amplitude quantile and the secondary mass."""
    pts = sorted((s for s in summaries if s["feasible"]), key=lambda s: (s["rm"], s["amplitude_q"]))
    front, best = [], math.inf
    for s in pts:
        if s["amplitude_q"] < best:
            front.append(s)
            best = s["amplitude_q"]
    return front


def paper_design(problem: Problem, material: Material, rms=(0.08, 0.10, 0.12, 0.15), d0_step=0.1):
    """The paper's pick: the smallest analytic A_c/A_u on the branch the paper draws (section 5: the
    valid root connected to the uncontrolled limit cycle, nominal chi and friction) over its mass
    ratios and a d0 grid inside the problem's ranges. None if no valid upper root."""
    (rlo, rhi), (dlo, dhi) = problem.rm_range, problem.d0_range
    best = None
    for rm in rms:
        if not rlo - 1e-12 <= rm <= rhi + 1e-12:
            continue
        for d0 in np.arange(dlo, dhi + 1e-9, d0_step):
            roots, _ = solve_all(params=Params(d0=float(d0), rm=rm, chi=material.chi_mean, **problem.friction))
            for s in roots:
                if s.ok and s.branch == "upper" and (best is None or s.Ac_over_Au < best[2]):
                    best = (rm, round(float(d0), 10), s.Ac_over_Au)
    if best is None:
        return None
    return dict(design=Design(best[0], best[1], material.name), analytic_Ac_over_Au=best[2])


def quantile_ci(values, quantile, n_boot=2000, seed=0, level=0.95):
    """Percentile bootstrap interval of a quantile (failed runs as +inf)."""
    v = np.where(np.isfinite(values), values, np.inf)
    rng = np.random.default_rng(seed)
    with np.errstate(invalid="ignore"):  # inf - inf inside np.quantile where failures sit at the quantile
        boots = np.quantile(v[rng.integers(0, len(v), (n_boot, len(v)))], quantile, axis=1, method="higher")
        lo, hi = np.quantile(boots, [(1 - level) / 2, (1 + level) / 2])
    return float(np.quantile(v, quantile, method="higher")), float(lo), float(hi)


def explain(e: Evaluation, problem: Problem) -> dict:
    """Why a design behaves as it does: per start, the spread over chi, the large-amplitude fraction."""
    per_start = {s: float(np.quantile(np.where(np.isfinite(e.amplitude), e.amplitude, np.inf)[[x == s for x in e.start]],
                                      problem.quantile, method="higher"))
                 for s in problem.starts if any(x == s for x in e.start)}
    ok = np.isfinite(e.amplitude)
    slope = float(np.polyfit(e.chi[ok], e.amplitude[ok], 1)[0]) if ok.sum() > 2 and np.ptp(e.chi[ok]) > 0 else float("nan")
    return dict(quantile_by_start=per_start, dA_dchi=slope,
                large_amplitude_fraction=float(np.mean(np.where(ok, e.amplitude, np.inf) > 0.5)))


def best_per_material(summaries):
    out = {}
    for s in summaries:
        if s["feasible"] and (s["material"] not in out or s["amplitude_q"] < out[s["material"]]["amplitude_q"]):
            out[s["material"]] = s
    return out


def study(problem: Problem, n_samples=64, n_verify=200, seed=0, n_rm=5, n_d0=9, levels=2, keep=3, progress=None,
          backend="local", scheduler=None, log=lambda m: None, store_dir=None) -> dict:
    """The whole design study: optimise on common samples, then verify the winner and the paper's
    pick on fresh samples (another seed) with a bootstrap interval of the quantile.

    progress: None, or a function of a label returning a progress callback (done, total).
    store_dir: keep every evaluated design there (evaluations.jsonl), so a killed study resumes."""
    from .design_store import Store

    samples = draw_samples(problem, n_samples, seed)
    store = None if store_dir is None else Store(store_dir, problem, samples, "optimise")
    if store is not None and store.other_settings:
        log(f"{store.path}: {store.other_settings} designs evaluated with other settings are kept but not reused")
    opt = optimise(problem, samples, n_rm, n_d0, levels, keep, progress, backend, scheduler, log, store)
    best = opt["best"]
    winner = Design(best["rm"], best["d0"], best["material"])
    fresh = draw_samples(problem, n_verify, seed + 10_007)
    paper = {m.name: paper_design(problem, m) for m in problem.materials}
    to_verify = [winner] + [p["design"] for p in paper.values() if p is not None and p["design"] != winner]
    log(f"verification: {len(to_verify)} designs x {n_verify} fresh samples")
    vstore = None if store_dir is None else Store(store_dir, problem, fresh, "verify")
    verified = evaluate(to_verify, problem, fresh, progress=progress and progress("verification"), backend=backend,
                        scheduler=scheduler, store=vstore)
    ver = [dict(design=v.design, quantile_ci=quantile_ci(v.amplitude, problem.quantile, seed=seed),
                median=float(np.nanmedian(v.amplitude)), why=explain(v, problem), evaluation=v) for v in verified]
    n_sims = len(opt["evaluations"]) * len(samples) + len(to_verify) * n_verify
    return dict(problem=problem, samples=samples, fresh=fresh, optimisation=opt, winner=winner,
                verification=ver, paper=paper, pareto=pareto_front(opt["summaries"]),
                per_material=best_per_material(opt["summaries"]), simulations=n_sims)
