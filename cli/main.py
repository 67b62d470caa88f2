"""The `impactdamper` command line. Every computing command takes --json [OUT]."""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from ..runtime.files import write_atomic
from ..runtime.params import PAPER_ALPHA, PAPER_BETA, PAPER_GAMMA, PAPER_RIG, InputError


def _clean(obj):
    """JSON-safe: NaN/inf become null (JSON has no NaN)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    return obj


def emit(args, data: dict, human: str):
    if args.json is None:
        print(human)
        return
    text = json.dumps(_clean(data), indent=2) + "\n"
    if args.json == "-":
        sys.stdout.write(text)
    else:
        write_atomic(Path(args.json), text)
        print(f"wrote {args.json}", file=sys.stderr)


def _number(name, lo=None, hi=None, lo_open=False):
    def parse(text):
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}") from None
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"{name} must be finite, got {text!r}")
        if lo is not None and (v <= lo if lo_open else v < lo):
            raise argparse.ArgumentTypeError(f"{name} must be {'>' if lo_open else '>='} {lo}, got {v}")
        if hi is not None and v > hi:
            raise argparse.ArgumentTypeError(f"{name} must be <= {hi}, got {v}")
        return v

    return parse


def _count(name):
    def parse(text):
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a whole number, got {text!r}") from None
        if v < 1:
            raise argparse.ArgumentTypeError(f"{name} must be >= 1, got {v}")
        return v

    return parse


def _add_json(p):
    p.add_argument("--json", nargs="?", const="-", default=None, metavar="OUT",
                   help="machine-readable output: to stdout, or to the file OUT (written atomically)")


def _add_recording(p):
    """A command that reads a recording (../shared/docs/recording-format.md)."""
    p.add_argument("recording", help="NAME.csv (time_s, displacement_m)")
    p.add_argument("--rig", help="rig sheet NAME.json (default: beside the CSV)")
    p.add_argument("--drop-bad-rows", action="store_true", help="skip unreadable or non-increasing rows (with a warning)")


def _add_friction(p):
    g = p.add_argument_group("friction model, eq. (6) (default: the paper's eq. (12))")
    g.add_argument("--alpha", type=_number("alpha"), default=PAPER_ALPHA, help="linear coefficient (< 0)")
    g.add_argument("--beta", type=_number("beta"), default=PAPER_BETA, help="quadratic coefficient")
    g.add_argument("--gamma", type=_number("gamma"), default=PAPER_GAMMA, help="cubic coefficient (> 0)")


def _add_damper(p):
    g = p.add_argument_group("impact damper (non-dimensional)")
    g.add_argument("--d0", type=_number("d0", 0, lo_open=True), required=True, help="half clearance d/(2 x0), > 0")
    g.add_argument("--rm", type=_number("rm", 0), required=True, help="mass ratio m/M, >= 0")
    g.add_argument("--chi", type=_number("chi", 0, 1, lo_open=True), required=True,
                   help="coefficient of restitution, 0 < chi <= 1")


def _subcommand(sub, name, func, help, description, damper=False):
    """A computing command: optional damper parameters, the friction model, --json."""
    p = sub.add_parser(name, help=help, description=description)
    if damper:
        _add_damper(p)
    _add_friction(p)
    _add_json(p)
    p.set_defaults(func=func)
    return p


def _friction(args):
    return {"alpha": args.alpha, "beta": args.beta, "gamma": args.gamma}


# --- commands -------------------------------------------------------------------------------
def cmd_derive(args):
    from ..derivation import emit as gen

    if args.report:
        from ..derivation.report import format_table, rows

        table = rows()
        emit(args, {"equations": table}, format_table(table))
        return 0
    if args.check:
        bad = gen.check(Path(args.out) if args.out else gen.GENERATED_DIR)
        if bad:
            for name, diff in bad:
                print(f"generated/{name} differs from the derivation:\n{diff}", file=sys.stderr)
            print("error: generated/ is out of date; run `impactdamper derive` and commit the result", file=sys.stderr)
            return 1
        print("generated/ matches the derivation")
        return 0
    written = gen.emit(Path(args.out) if args.out else gen.GENERATED_DIR)
    print("regenerated: " + (", ".join(written) if written else "nothing changed"))
    return 0


def cmd_limit_cycle(args):
    from ..runtime.analytic import limit_cycle
    from ..runtime.params import Params

    p = Params(**_friction(args))
    lc = limit_cycle(p)
    rig = PAPER_RIG
    data = {**lc, "A1_mm": rig.metres(lc["A1"]) * 1e3, "peak_to_peak_mm": rig.metres(lc["peak_to_peak"]) * 1e3,
            "mean_shift_mm": rig.metres(lc["mean_shift"]) * 1e3, "frequency_Hz": rig.hertz(1.0),
            "rig": {"M_kg": rig.M, "k_N_per_m": rig.k, "x0_m": rig.x0}, "params": p.as_dict()}
    human = (f"A1 = {lc['A1']:.5f} (non-dimensional), eq. (11)\n"
             f"paper's rig (x0 = {rig.x0 * 1e3:g} mm): A1 = {data['A1_mm']:.3f} mm, peak-to-peak "
             f"{data['peak_to_peak_mm']:.3f} mm, mean shift {data['mean_shift_mm']:.3f} mm, "
             f"{data['frequency_Hz']:.2f} Hz")
    emit(args, data, human)
    return 0


def cmd_solve(args):
    from ..runtime.analytic import solve
    from ..runtime.params import Params

    sol = solve(params=Params(d0=args.d0, rm=args.rm, chi=args.chi, **_friction(args)))
    d = sol.as_dict()
    if sol.ok:
        human = (f"a = {sol.a:.6f}  Omega = {sol.Omega:.6f}  tau1 = {sol.tau1:.6f}  Ac/Au = {sol.Ac_over_Au:.4f}\n"
                 f"rho1 = {sol.rho1:.6f}  rho2 = {sol.rho2:.6f}  v1 = {sol.v1:.5f}  v2 = {sol.v2:.5f}")
    else:
        human = ("no valid two-impact periodic solution: " + "; ".join(sol.problems))
    emit(args, d, human)
    return 0 if sol.ok else 3


def cmd_simulate(args):
    from ..runtime.params import Params
    from ..runtime.simulate import simulate

    p = Params(d0=args.d0, rm=args.rm, chi=args.chi, **_friction(args))
    if args.starts:
        from ..runtime.simulate import attractors

        def progress(i):
            print(f"\rstart {i}/{args.starts}", end="", file=sys.stderr, flush=True)

        groups = attractors(p, args.starts, periods=args.periods, progress=progress)
        print(file=sys.stderr)
        lines = [f"{len(groups)} distinct steady state(s) from {args.starts} starts:"]
        lines += [f"  Ac/Au = {g['Ac_over_Au']:.4f}  Omega = {g['Omega']:.5f}  pattern = {g['pattern'] or '-'}  "
                  f"from {len(g['starts'])} start(s): {', '.join(g['starts'][:3])}" for g in groups]
        emit(args, {"attractors": groups, "params": p.as_dict()}, "\n".join(lines))
        return 0
    r = simulate(p, start=args.start, periods=args.periods, measure_fraction=args.measure,
                 keep_series=args.series)
    rig = PAPER_RIG
    d = r.as_dict(series=args.series)
    d["rig_units"] = {"peak_to_peak_mm": rig.metres(2 * r.amplitude) * 1e3, "mean_mm": rig.metres(r.mean) * 1e3,
                      "frequency_Hz": rig.hertz(r.Omega), "rig": {"M_kg": rig.M, "k_N_per_m": rig.k, "x0_m": rig.x0}}
    human = (f"amplitude = {r.amplitude:.5f} (Ac/Au = {r.Ac_over_Au:.4f})  a1 = {r.a1:.5f}  Omega = {r.Omega:.5f}  "
             f"mean = {r.mean:.5f}\nimpacts per cycle = {r.impacts_per_cycle:.3f}  pattern = {r.pattern or '-'}  "
             f"start = {r.start}  status: {r.status}\n"
             f"paper's rig: peak-to-peak {d['rig_units']['peak_to_peak_mm']:.2f} mm, mean {d['rig_units']['mean_mm']:.3f} mm, "
             f"{d['rig_units']['frequency_Hz']:.3f} Hz")
    emit(args, d, human)
    return 0 if r.status == "ok" else 4


def parse_range(name, text):
    """'start:stop:step' (stop included) or 'a,b,c' -> list of floats."""
    try:
        if ":" in text:
            a, b, h = (float(v) for v in text.split(":"))
            if not (h > 0 and b >= a):
                raise ValueError
            n = int(math.floor((b - a) / h + 1e-9)) + 1
            vals = [a + i * h for i in range(n)]
        else:
            vals = [float(v) for v in text.split(",")]
    except ValueError:
        raise InputError(f"{name} must be start:stop:step with step > 0 and stop >= start, or a comma list; "
                         f"got {text!r}") from None
    if not vals or not all(math.isfinite(v) for v in vals):
        raise InputError(f"{name} must hold finite numbers; got {text!r}")
    return [round(v, 12) for v in vals]


def _orbit_line(o):
    mods = ", ".join(f"{abs(complex(*m)):.4g}" for m in o.multipliers)
    return (f"periodic orbit {o.pattern}: Omega = {o.Omega:.6f}  tau1 = {o.tau1:.6f}  a1 = {o.a1:.5f}  "
            f"Ac/Au = {o.Ac_over_Au:.4f}\n|multipliers| = {mods}: "
            + ("STABLE" if o.stable else "UNSTABLE: the simulated steady state is another motion"))


def cmd_orbit(args):
    from ..runtime.orbit import continue_orbit, find_orbit, guess_from_simulation
    from ..runtime.params import Params

    p = Params(d0=args.d0, rm=args.rm, chi=args.chi, **_friction(args))
    pattern = args.pattern or "RL"
    if args.cont:
        if args.guess != "analytic":
            raise InputError("--continue starts from the analytic solution; it cannot be combined with --guess")
        d0s = parse_range("--continue", args.cont)
        if min(d0s) <= 0:
            raise InputError("--continue: d0 values must be > 0")

        def progress(i):
            print(f"\rd0 {i}/{len(d0s)}", end="", file=sys.stderr, flush=True)

        orbits = continue_orbit(p, d0s, pattern, progress=progress)
        print(file=sys.stderr)
        lines = [f"{'d0':>6} {'Omega':>9} {'Ac/Au':>7} {'max|mult|':>10}  verdict"]
        for d0, o in zip(d0s, orbits):
            if o.converged:
                mx = max(abs(complex(*m)) for m in o.multipliers)
                lines.append(f"{d0:6.3f} {o.Omega:9.6f} {o.Ac_over_Au:7.4f} {mx:10.4g}  {'stable' if o.stable else 'UNSTABLE'}")
            else:
                lines.append(f"{d0:6.3f} {'-':>9} {'-':>7} {'-':>10}  no orbit: {o.message}")
        emit(args, {"pattern": pattern, "orbits": [dict(o.as_dict(), d0=d0) for d0, o in zip(d0s, orbits)]},
             "\n".join(lines))
        return 0
    if args.guess == "analytic":
        guess = None
    elif args.guess == "simulate":
        sim_pattern, guess = guess_from_simulation(p, start=args.start)
        if args.pattern and args.pattern != sim_pattern:
            raise InputError(f"the simulation settles to the pattern {sim_pattern}, not --pattern {args.pattern}")
        pattern = sim_pattern
    else:
        try:
            guess = [float(v) for v in args.guess.split(",")]
        except ValueError:
            guess = []
        if len(guess) != 3 or not all(math.isfinite(v) for v in guess):
            raise InputError("--guess must be 'analytic', 'simulate' or three numbers x1,y1,y2 (the state just after "
                             f"a right-wall impact), got {args.guess!r}")
    o = find_orbit(p, pattern=pattern, guess=guess)
    human = _orbit_line(o) if o.converged else f"no periodic orbit with pattern {o.pattern}: {o.message}"
    emit(args, o.as_dict(), human)
    return 0 if o.converged else 3


def cmd_sweep(args):
    from ..runtime.sweep import Progress, grid, sweep, write_csv

    d0s = parse_range("--d0", args.d0)
    rms = parse_range("--rm", args.rm)
    chis = parse_range("--chi", args.chi)
    for name, vals, ok, what in (("--d0", d0s, lambda v: v > 0, "> 0"), ("--rm", rms, lambda v: v >= 0, ">= 0"),
                                 ("--chi", chis, lambda v: 0 < v <= 1, "in (0, 1]")):
        bad = [v for v in vals if not ok(v)]
        if bad:
            raise InputError(f"{name}: every value must be {what}; got {bad[0]}")
    starts = args.start.split(",")
    for st in starts:
        if st not in ("limit-cycle", "rest"):
            raise InputError(f"--start for a sweep must be limit-cycle, rest or both (comma list); got {st!r}")
    if args.method != "numeric" and args.start != "limit-cycle":
        raise InputError("--start applies to --method numeric only")
    cases = grid(d0s, rms, chis, starts if args.method == "numeric" else ["limit-cycle"])
    if args.backend == "dask" and not args.scheduler:
        raise InputError("--backend dask needs --scheduler ADDRESS (e.g. tcp://10.0.0.5:8786)")
    rows = sweep(cases, args.method, _friction(args), periods=args.periods, backend=args.backend,
                 scheduler=args.scheduler, progress=None if args.quiet else Progress(f"{args.method} sweep"),
                 threads=args.threads)
    write_csv(args.out, rows)
    from collections import Counter

    counts = Counter(r["status"] for r in rows)
    summary = {"out": args.out, "cases": len(rows), "statuses": dict(counts)}
    emit(args, summary, f"wrote {args.out}: {len(rows)} cases; " + ", ".join(f"{k}: {v}" for k, v in counts.items()))
    return 0


def cmd_reproduce(args):
    from ..runtime.reproduce import reproduce

    path = reproduce(args.out, quick=args.quick, log=lambda m: print(m, file=sys.stderr))
    emit(args, {"report": str(path)}, f"report: {path}")
    return 0


def cmd_diagnose(args):
    from ..runtime.diagnose import diagnose
    from ..runtime.recording import load_recording

    rec = load_recording(args.recording, args.rig, drop_bad_rows=args.drop_bad_rows)
    _warn(rec.warnings)
    d = diagnose(rec, log=(lambda m: print(m, file=sys.stderr)) if args.verbose else (lambda m: None),
                 plots_dir=args.plots)
    v = d["verdict"]
    lines = [f"verdict: {v['effect']}", f"  {v['explanation']}",
             f"  RMS ({v['group']}, m): before {v['rms_before']:.4g}, after {v['rms_after']:.4g}"]
    lines.append("where: " + d["mismatch"]["summary"])
    if v["effect"] in ("none", "unexplained") and d.get("detection_limits"):
        lines.append("  nothing larger than: " + "; ".join(
            f"{e}: " + ", ".join(f"{k} {x:.2g}" for k, x in lim.items()) for e, lim in d["detection_limits"].items()))
    for c in d["candidates"]:
        if c["applicable"]:
            lines.append(f"  {c['effect']:<22} delta BIC {c['delta_bic']:10.1f}  RMS gain {c['gain'] * 100:6.1f} %  "
                         f"held-out gain {c['cv_gain'] * 100:6.1f} %" + ("  <- accepted" if c["accepted"] else ""))
        else:
            lines.append(f"  {c['effect']:<22} not applicable: {c['note']}")
    emit(args, d, "\n".join(lines))
    return 0


def _warn(warnings):
    for w in warnings:
        print(f"warning: {w}", file=sys.stderr)


def cmd_convert(args):
    from ..runtime.convert import colas2019

    csv_path, json_path = colas2019(args.file, args.out)
    emit(args, {"csv": str(csv_path), "rig": str(json_path)}, f"wrote {csv_path} and {json_path}")
    return 0


def cmd_identify(args):
    from ..runtime.identify import identify, model_vs_measurement
    from ..runtime.recording import load_recording

    rec = load_recording(args.recording, args.rig, drop_bad_rows=args.drop_bad_rows)
    fit = identify(rec, fit_omega=not args.rig_frequency)
    _warn(fit["warnings"])
    if args.plot:
        from ..runtime.plots import plot_identification

        plot_identification(args.plot, *model_vs_measurement(rec, fit, fit_omega=not args.rig_frequency), fit)
        fit["plot"] = args.plot
    m = fit["methods"]
    lines = [f"{'method':>10} {'alpha':>10} {'beta':>10} {'gamma':>10} {'x0 (mm)':>9} {'fit error':>9}"]
    for k in ("paper", "weak_form"):
        f = m[k]
        lines.append(f"{k:>10} {f['alpha']:10.5g} {f['beta']:10.5g} {f['gamma']:10.5g} {f['x0'] * 1e3:9.4f} {f['fit_error']:9.4f}")
    lines.append(f"estimate (weak_form): alpha = {fit['alpha']:.5g}, beta = {fit['beta']:.5g}, gamma = {fit['gamma']:.5g}; "
                 f"omega = {fit['omega_rad_per_s']:.4g} rad/s; {fit['spikes_removed']} spike(s) removed")
    if "source" in fit:
        lines.append(f"data: {fit['source'].get('dataset', fit['source']) if isinstance(fit['source'], dict) else fit['source']}")
    emit(args, fit, "\n".join(lines))
    return 0


class _Parser(argparse.ArgumentParser):
    """Usage errors as one `error:` line, exit status 2."""

    def error(self, message):
        self.exit(2, f"error: {self.prog}: {message}\n")


def build_parser():
    ap = _Parser(prog="impactdamper", description=__doc__.split("\n")[0] if __doc__ else None)
    ap.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=_Parser)

    p = sub.add_parser("derive", help="regenerate generated/ from derivation/ (or --check, --report)",
                       description="Run the SymPy derivation and emit the numba kernels into generated/.")
    m = p.add_mutually_exclusive_group()
    m.add_argument("--check", action="store_true", help="exit 1 if generated/ differs from what the derivation emits")
    m.add_argument("--report", action="store_true", help="printed vs derived form of every equation touched")
    p.add_argument("--out", help="target folder instead of generated/ (for tests)")
    _add_json(p)
    p.set_defaults(func=cmd_derive)

    _subcommand(sub, "limit-cycle", cmd_limit_cycle, "eq. (11): amplitude of the uncontrolled limit cycle",
                "Averaged limit-cycle amplitude A1 (eq. (11)), non-dimensional and in mm for the paper's rig.")

    _subcommand(sub, "solve", cmd_solve, "two-impact periodic solution by equivalent linearization",
                "Solve the eliminated 3-equation system of section 5.2 for (a, Omega, tau1), recover the other "
                "unknowns and check the solution is a two-impact motion. Exit status 3 when no valid solution is "
                "found.", damper=True)

    p = _subcommand(sub, "simulate", cmd_simulate, "event-driven simulation of eq. (13) with impacts",
                    "Integrate the oscillator with the impact damper (Dormand-Prince 5(4), impacts located on the "
                    "dense output) and measure the steady state over the last part of the run. --rm 0 is the "
                    "uncontrolled oscillator of section 2. Exit status 4 when a safety limit stopped the run.",
                    damper=True)
    p.add_argument("--start", default="limit-cycle",
                   help="'limit-cycle' (default: damper engaged on the grown oscillation, secondary centred at rest), "
                        "'rest' (primary displaced by 0.01 x0), or x1,y1,x2,y2")
    p.add_argument("--periods", type=_number("periods", 0, lo_open=True), default=400.0,
                   help="natural periods (2 pi) to integrate (default 400)")
    p.add_argument("--measure", type=_number("measure", 0, 1, lo_open=True), default=0.25,
                   help="fraction of the run, at its end, that is measured (default 0.25)")
    p.add_argument("--series", action="store_true", help="include time series and power spectrum in --json")
    p.add_argument("--starts", type=_count("starts"), default=0, metavar="N",
                   help="simulate from N starts (limit-cycle, rest, then seeded random states) and list the "
                        "distinct steady states instead")

    p = _subcommand(sub, "orbit", cmd_orbit, "exact periodic orbit by shooting, with Floquet multipliers",
                    "Newton on the impact return map (section: just after a right-wall impact) for the impact "
                    "pattern given, started from the analytical solution, from a simulation's steady state, or from a "
                    "state. Multipliers are eigenvalues of the return map's Jacobian (variational equations and "
                    "saltation matrices); stable when all |multiplier| < 1. Exit status 3 when no orbit is found.",
                    damper=True)
    p.add_argument("--pattern", help="walls hit in one period, starting with R (default RL; with --guess simulate: "
                                     "the simulation's)")
    p.add_argument("--guess", default="analytic",
                   help="'analytic' (default: the two-impact solution of `solve`), 'simulate' (the motion a simulation "
                        "settles to, with its pattern), or x1,y1,y2 just after a right-wall impact")
    p.add_argument("--start", default="limit-cycle", help="start of the simulation for --guess simulate")
    p.add_argument("--continue", dest="cont", metavar="D0_RANGE",
                   help="continue the orbit in d0 over start:stop:step (stop included), each from the previous one")
    p = _subcommand(sub, "sweep", cmd_sweep, "sweep d0 x rm x chi by solve, simulate or orbit; one CSV row per case",
                    "Run many cases and write one CSV row per case (parameters, measures, status). Ranges are "
                    "start:stop:step with stop included, or comma lists. The local backend runs numeric cases in "
                    "parallel threads (numba prange); --backend dask sends chunks of cases to a dask.distributed "
                    "cluster.")
    p.add_argument("--method", choices=["analytic", "numeric", "orbit"], default="numeric")
    p.add_argument("--d0", required=True, help="range start:stop:step or list, e.g. 0.2:2.4:0.05")
    p.add_argument("--rm", required=True, help="range or list, e.g. 0.08,0.1,0.12,0.15")
    p.add_argument("--chi", required=True, help="range or list, e.g. 0.5,0.6,0.7,0.8")
    p.add_argument("--periods", type=_number("periods", 0, lo_open=True), default=400.0,
                   help="natural periods integrated per numeric case; the last quarter is measured (default 400)")
    p.add_argument("--start", default="limit-cycle", help="numeric start(s): limit-cycle, rest, or limit-cycle,rest")
    p.add_argument("--out", required=True, help="CSV file to write (atomically)")
    p.add_argument("--backend", choices=["local", "dask"], default="local")
    p.add_argument("--scheduler", help="dask scheduler address for --backend dask")
    p.add_argument("--threads", type=_count("threads"), help="numba threads for the local backend (default: all cores)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")

    p = sub.add_parser("diagnose", help="find the physics the model leaves out, from a recording",
                       description="Calibrate the paper's model to a recording piece by piece (between impacts, at "
                                   "impacts), locate where it misfits, test candidate physics (derivation/"
                                   "extensions.py) by BIC with a noise model and held-out data, and say which effect "
                                   "is missing, none, or unexplained.")
    _add_recording(p)
    p.add_argument("--plots", metavar="DIR", help="write recording.png, residual.png and where.png into DIR")
    p.add_argument("--verbose", action="store_true", help="progress of the fits on stderr")
    _add_json(p)
    p.set_defaults(func=cmd_diagnose)

    p = sub.add_parser("reproduce", help="the paper as a report: report.md with figures and their CSV data",
                       description="Reproduce the paper: Table 1, eq. (11), Figs. 5-6, 9, 10-11 (all chi and rm, with "
                                   "exact orbits and their stability), the conclusions checked one by one, sensitivity "
                                   "to chi, and friction identification (synthetic and real recordings).")
    p.add_argument("--out", default="reproduction", help="output folder (default: reproduction/)")
    p.add_argument("--quick", action="store_true", help="coarse grids: a few minutes on 2 cores")
    _add_json(p)
    p.set_defaults(func=cmd_reproduce)

    p = sub.add_parser("convert", help="convert a published dataset to the recording format",
                       description="Convert a recording of a published dataset into NAME.csv + NAME.json "
                                   "(../shared/docs/recording-format.md), keeping the source's attribution in the JSON.")
    p.add_argument("dataset", choices=["colas2019"], help="colas2019: npusteln/stickslip .mat files (Colas et al. 2019)")
    p.add_argument("file", help="the source file, e.g. k168Nm_v4300.mat")
    p.add_argument("--out", required=True, help="output folder")
    _add_json(p)
    p.set_defaults(func=cmd_convert)

    p = sub.add_parser("identify", help="identify alpha, beta, gamma (and x0) from a displacement recording",
                       description="Fit the friction coefficients of eq. (6) to a recording: the paper's method "
                                   "(backward differences at 256 Hz, least squares) and a weak-form fit (de-spiked, "
                                   "Savitzky-Golay velocity, integrated against test functions); the weak-form "
                                   "estimate is reported as alpha, beta, gamma.")
    _add_recording(p)
    p.add_argument("--rig-frequency", action="store_true",
                   help="keep omega = sqrt(k/M) from the rig sheet instead of fitting it")
    p.add_argument("--plot", metavar="PNG", help="plot model against measurement")
    _add_json(p)
    p.set_defaults(func=cmd_identify)
    return ap


def main(argv=None):
    ap = build_parser()
    args = ap.parse_args(argv)
    try:
        return args.func(args)
    except InputError as exc:
        if args.debug:
            raise
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into a reader that stopped (head): not an error
        return 0
    except OSError as exc:  # a file that cannot be read or written (permissions, a folder in the way)
        if args.debug:
            raise
        print(f"error: {exc.filename or ''}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug, not an input problem: one line, and the way to see more
        if args.debug:
            raise
        print(f"error: internal error ({type(exc).__name__}: {exc}); run with --debug for the traceback, and please "
              "report it", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
