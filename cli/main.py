"""The `impactdamper` command line. Every computing command takes --json (stdout) or --json=OUT."""
from __future__ import annotations

import argparse
import gc
import json
import math
import sys
from pathlib import Path

from ..runtime.files import write_atomic
from ..runtime.params import FRICTION, PAPER_ALPHA, PAPER_BETA, PAPER_GAMMA, InputError
from .rig import apply_rig, check_outputs, with_si
from .rig import warn as _warn
from .usage import JSON_FILE, Parser, split_json_eq


def _clean(obj):
    """JSON-safe: NaN/inf become null (JSON has no NaN)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    return obj


def _source_words(src) -> str:
    """A recording's `source` on its rig sheet, in words: the dataset, or who simulated it, else as given."""
    if not isinstance(src, dict):
        return str(src)
    if "dataset" in src:
        return str(src["dataset"])
    if "simulated_by" in src:
        return f"simulated by `{src['simulated_by']}`" + (" (its parameters are in the rig sheet's source)"
                                                          if src.get("params") else "")
    return json.dumps(src)


def emit(args, data: dict, human: str):
    if args.json is None:
        print(human)
        return
    text = json.dumps(_clean(data), indent=2) + "\n"
    if args.json == "-":
        sys.stdout.write(text)
    else:  # the file holds the data; the reader still sees the answer
        write_atomic(Path(args.json), text)
        print(human)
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


def _add_json(p, positionals=False):
    """--json: JSON to stdout; --json=OUT: to the file OUT. On a command with positional arguments a bare --json
    never takes the next word (`identify --json REC.csv` reads REC.csv); elsewhere `--json OUT` works too."""
    if positionals:
        p.add_argument("--json", action="store_const", const="-", default=None,
                       help="machine-readable output to stdout; --json=OUT writes it to the file OUT (atomically)")
    else:
        p.add_argument("--json", nargs="?", const="-", default=None, metavar="OUT",
                       help="machine-readable output to stdout; --json=OUT (or --json OUT) writes it to the file "
                            "OUT (atomically)")
    p.add_argument(JSON_FILE, dest="json", help=argparse.SUPPRESS)


def _add_format(p):
    p.add_argument("--format", choices=["png", "pdf", "svg"],
                   help="figure format (default png; pdf and svg are vector, for papers)")


def _add_recording(p):
    """A command that reads a recording (docs/recording-format.md)."""
    p.add_argument("recording", help="NAME.csv (time_s and displacement_m or acceleration_m_per_s2; see "
                                     "docs/recording-format.md), or NAME.npz, NAME.parquet")
    p.add_argument("--rig", metavar="RIG.json", help="rig sheet NAME.json (default: beside the CSV)")
    p.add_argument("--drop-bad-rows", action="store_true", help="skip unreadable or non-increasing rows (with a warning)")


def _add_friction(p):
    g = p.add_argument_group("friction model, eq. (6) (default: the paper's eq. (12))")
    g.add_argument("--alpha", type=_number("alpha"), help=f"linear coefficient (< 0; default {PAPER_ALPHA} or the rig sheet's)")
    g.add_argument("--beta", type=_number("beta"), help=f"quadratic coefficient (default {PAPER_BETA} or the rig sheet's)")
    g.add_argument("--gamma", type=_number("gamma"), help=f"cubic coefficient (> 0; default {PAPER_GAMMA} or the rig sheet's)")


def _add_damper(p):
    g = p.add_argument_group("impact damper (non-dimensional; required unless --rig gives them)")
    g.add_argument("--d0", type=_number("d0", 0, lo_open=True), help="half clearance d/(2 x0), > 0")
    g.add_argument("--rm", type=_number("rm", 0), help="mass ratio m/M, >= 0")
    g.add_argument("--chi", type=_number("chi", 0, 1, lo_open=True), help="coefficient of restitution, 0 < chi <= 1")


def _add_rig(p, kind):
    """--rig RIG.json on a computing command; kind: which parameters the sheet may give ('friction': alpha, beta,
    gamma; 'damper': also d0, rm, chi; 'ranges': also the sweep's d0, rm, chi ranges)."""
    p.add_argument("--rig", metavar="RIG.json",
                   help="rig sheet (docs/recording-format.md): parameters not given as options come from it "
                        "(rm = m/M, d0 = d/(2 x0), chi, friction) and results are also printed in SI")
    p.set_defaults(rig_params=kind)


def _subcommand(sub, name, func, help, description, damper=False):
    """A computing command: optional damper parameters, the friction model, --rig, --json."""
    p = sub.add_parser(name, help=help, description=description)
    if damper:
        _add_damper(p)
    _add_friction(p)
    _add_rig(p, "damper" if damper else "friction")
    _add_json(p)
    p.set_defaults(func=func)
    return p


def _progress(label):
    """Progress on stderr: a redrawn bar on a terminal, a line per tenth in a log file (never `\r`)."""
    from ..runtime.sweep import Progress

    return Progress(label)


def _add_integrator(p):
    p.add_argument("--integrator", choices=("dop853", "dp5"), default="dop853",
                   help="event-driven scheme: DOP853 (default, faster at equal accuracy) or Dormand-Prince 5(4)")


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
    from ..runtime.rigsetup import si_limit_cycle

    p = Params(**_friction(args))
    lc = limit_cycle(p)
    data = {**lc, "params": p.as_dict()}
    human = f"A1 = {lc['A1']:.5f}, peak-to-peak {lc['peak_to_peak']:.5f}, mean shift {lc['mean_shift']:.5f} " \
            "(non-dimensional, in x0), eq. (11)"
    rig = args.setup.rig
    emit(args, *with_si(args, data, human, si_limit_cycle(rig, lc) if rig else None))
    return 0


def _root_line(s):
    return f"a = {s.a:.4f} (Ac/Au {s.Ac_over_Au:.3f}), Omega = {s.Omega:.4f}, tau1 = {s.tau1:.4f}, {s.branch} branch"


def cmd_solve(args):
    from ..runtime.analytic import solve, solve_all
    from ..runtime.params import Params
    from ..runtime.rigsetup import si_solution

    p = Params(d0=args.d0, rm=args.rm, chi=args.chi, **_friction(args))
    roots, chosen = solve_all(params=p)
    sol = chosen if chosen is not None else solve(params=p)  # solve() explains why nothing is valid
    d = sol.as_dict()
    d["roots"] = [r.as_dict() for r in roots]
    d["chosen_root"] = next((i for i, r in enumerate(roots) if r is chosen), None)
    if sol.ok:
        human = (f"a = {sol.a:.6f}  Omega = {sol.Omega:.6f}  tau1 = {sol.tau1:.6f}  Ac/Au = {sol.Ac_over_Au:.4f}\n"
                 f"rho1 = {sol.rho1:.6f}  rho2 = {sol.rho2:.6f}  v1 = {sol.v1:.5f}  v2 = {sol.v2:.5f}\n"
                 f"printed: the largest valid root, on the {sol.branch} branch "
                 + ("(connected to the uncontrolled limit cycle by continuation in rm)" if sol.branch == "upper"
                    else "(not connected to the uncontrolled limit cycle: no valid upper root here)"))
    else:
        human = ("no valid two-impact periodic solution: " + "; ".join(sol.problems))
    others = [r for r in roots if r is not chosen]
    if others:
        human += f"\n{len(others)} other root(s) of the 3 equations:"
        for r in others:
            why = "rejected: " + "; ".join(r.problems) if r.problems else "valid, smaller a"
            human += f"\n  {_root_line(r)}: {why}"
    if sol.ok:
        human += ("\nvalid = solves the 11 equations of section 5.2 and passes the two-impact checks; whether the "
                  "motion exists is for `orbit` (exact orbit, multipliers) and `simulate`")
    rig = args.setup.rig
    emit(args, *with_si(args, d, human, si_solution(rig, d, args.rm) if rig and sol.ok else {}))
    return 0 if sol.ok else 3


def cmd_simulate(args):
    from ..runtime.params import Params
    from ..runtime.simulate import simulate

    p = Params(d0=args.d0, rm=args.rm, chi=args.chi, **_friction(args))
    if args.write_recording:
        return _write_recording(args, p)
    if args.starts:
        from ..runtime.simulate import attractors

        bar = _progress("starts")
        groups = attractors(p, args.starts, periods=args.periods, progress=lambda i: bar(i, args.starts))
        lines = [f"{len(groups)} distinct steady state(s) from {args.starts} starts:"]
        lines += [f"  Ac/Au = {g['Ac_over_Au']:.4f}  Omega = {g['Omega']:.5f}  pattern = {g['pattern'] or '-'}  "
                  f"{g['class']} (lambda_max {g['lyapunov']:+.4f})  "
                  f"from {len(g['starts'])} start(s): {', '.join(g['starts'][:3])}" for g in groups]
        rig = args.setup.rig
        if rig:  # SI beside each steady state
            for g in groups:
                g["si"] = {"amplitude_mm": g["amplitude"] * rig.x0 * 1e3, "frequency_Hz": rig.hertz(g["Omega"])}
            lines += [f"  Ac/Au = {g['Ac_over_Au']:.4f}: amplitude {g['si']['amplitude_mm']:.5g} mm, "
                      f"{g['si']['frequency_Hz']:.5g} Hz" for g in groups]
        emit(args, {"attractors": groups, "params": p.as_dict(), "rig_setup": args.setup.as_dict()},
             "\n".join(lines + [args.setup.describe()]))
        return 0
    from ..runtime.rigsetup import si_simulation

    r = simulate(p, start=args.start, periods=args.periods, measure_fraction=args.measure,
                 keep_series=args.series, integrator=args.integrator)
    d = r.as_dict(series=args.series)
    if args.lyapunov_periods > 0 and r.final is not None and r.status == "ok":
        from ..runtime.lyapunov import motion_from

        motion = motion_from(p, *r.final, periods=args.lyapunov_periods)
        d["motion"] = motion.as_dict()
        motion_txt = f"\nmotion (next {args.lyapunov_periods:g} periods): {motion.describe()}"
        walls_only = motion.cls != "periodic" and r.pattern not in ("", "not repeating")
    else:
        motion_txt, walls_only = "", False
    human = (f"amplitude = {r.amplitude:.5f} (Ac/Au = {r.Ac_over_Au:.4f})  a1 = {r.a1:.5f}  Omega = {r.Omega:.5f}  "
             f"mean = {r.mean:.5f}\nimpacts per cycle = {r.impacts_per_cycle:.3f}  pattern = {r.pattern or '-'}"
             f"{' (walls only: the state does not repeat)' if walls_only else ''}  "
             f"start = {r.start}  status: {r.status}" + motion_txt)
    rig = args.setup.rig
    emit(args, *with_si(args, d, human, si_simulation(rig, d) if rig else None))
    return 0 if r.status == "ok" else 4


def _write_recording(args, p):
    """simulate --rig RIG.json --write-recording OUT.csv: the steady motion as a recording plus its rig sheet."""
    from ..runtime.recording_writer import rig_sheet_of, simulated_recording, write_recording

    rig = args.setup.rig
    if rig is None or not args.rig:
        raise InputError("--write-recording needs --rig RIG.json (a recording is in SI: the rig's mass, stiffness "
                         "and static offset set its scales)")
    if Path(args.write_recording).with_suffix(".json").resolve() == Path(args.rig).resolve():
        raise InputError(f"--write-recording {args.write_recording} would overwrite the rig sheet {args.rig} with "
                         "the simulated one (it goes beside the CSV as .json): choose another name")
    t, X, status, noise = simulated_recording(p, rig, args.sampling_Hz, args.seconds, args.noise_m, args.seed,
                                              start=args.start, transient_periods=args.periods)
    provenance = {"simulated_by": "impactdamper simulate", "params": p.as_dict(), "sampling_Hz": args.sampling_Hz,
                  "noise_m": noise, "seed": args.seed, "transient_periods": args.periods}
    sheet = rig_sheet_of(p, rig, getattr(args, "belt_speed_m_per_s", None), provenance)
    csv_path, json_path = write_recording(args.write_recording, t, X, sheet)
    d = {"recording": str(csv_path), "rig_sheet": str(json_path), "samples": len(t), "seconds": float(t[-1]),
         "sampling_Hz": args.sampling_Hz, "noise_m": noise, "status": status, "params": p.as_dict(),
         "rig_setup": args.setup.as_dict()}
    human = (f"wrote {csv_path} ({len(t)} samples, {t[-1]:.4g} s at {args.sampling_Hz:g} Hz, displacement in m, "
             f"white noise {noise:.3g} m{' (0.1 % of the half peak-to-peak, the default)' if args.noise_m is None else ''}"
             f"{'; noise-free: diagnose scales misfits by the noise' if noise == 0 else ''}) and its rig sheet {json_path}, "
             f"after {args.periods:g} natural periods "
             f"from '{args.start}'; try `impactdamper diagnose {csv_path}`")
    emit(args, d, human + "\n" + args.setup.describe())
    return 0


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


def _compare_with_simulation(p, o, start, human, d):
    """Is the simulated motion this orbit? Measured on the section, not by pattern or frequency."""
    from ..runtime.orbit import is_on_orbit, section_distance, simulated_motion_state

    y, _ = simulated_motion_state(p, start)
    dist = section_distance(p, o, y)
    on = is_on_orbit(dist, o)
    d["simulation"] = {"start": start, "periods": 300, "section_distance": dist, "is_this_orbit": on}
    human += (f"\nthe simulation from {start} (after 300 periods) is {dist:.3g} from this orbit on the impact section: "
              + ("it IS this orbit" if on else "it is NOT this orbit (another motion with the same walls)"))
    return human, d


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

        bar = _progress("continuation in d0")
        orbits = continue_orbit(p, d0s, pattern, progress=lambda i: bar(i, len(d0s)))
        lines = [f"{'d0':>6} {'Omega':>9} {'Ac/Au':>7} {'max|mult|':>10}  verdict"]
        for d0, o in zip(d0s, orbits):
            if o.converged:
                mx = max(abs(complex(*m)) for m in o.multipliers)
                lines.append(f"{d0:6.3f} {o.Omega:9.6f} {o.Ac_over_Au:7.4f} {mx:10.4g}  {'stable' if o.stable else 'UNSTABLE'}")
            else:
                lines.append(f"{d0:6.3f} {'-':>9} {'-':>7} {'-':>10}  no orbit: {o.message}")
        rows = [dict(o.as_dict(), d0=d0) for d0, o in zip(d0s, orbits)]
        if args.setup.rig:  # SI beside each orbit
            from ..runtime.rigsetup import si_orbit

            for r, o in zip(rows, orbits):
                r["si"] = si_orbit(args.setup.rig, r) if o.converged else {}
        emit(args, {"pattern": pattern, "orbits": rows, "rig_setup": args.setup.as_dict()},
             "\n".join(lines + [args.setup.describe()]))
        return 0
    if args.guess == "analytic":
        guess = None
    elif args.guess == "simulate":
        sim_pattern, guess = guess_from_simulation(p, start=args.start)
        if args.pattern and args.pattern != sim_pattern:
            raise InputError(f"the simulation settles to the pattern {sim_pattern}, not --pattern {args.pattern}")
        pattern = sim_pattern
    else:
        guess = _three_numbers(args.guess, "--guess must be 'analytic', 'simulate' or three numbers x1,y1,y2 (the "
                                           "state just after a right-wall impact)")
    from ..runtime.rigsetup import si_orbit

    o = find_orbit(p, pattern=pattern, guess=guess)
    human = _orbit_line(o) if o.converged else f"no periodic orbit with pattern {o.pattern}: {o.message}"
    d = o.as_dict()
    if args.guess == "simulate" and o.converged:
        human, d = _compare_with_simulation(p, o, args.start, human, d)
    rig = args.setup.rig
    emit(args, *with_si(args, d, human, si_orbit(rig, d) if rig and o.converged else {}))
    return 0 if o.converged else 3


def _three_numbers(text, message):
    """x,y,z as three finite floats, else the input error `message`, got TEXT."""
    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        vals = []
    if len(vals) != 3 or not all(math.isfinite(v) for v in vals):
        raise InputError(f"{message}, got {text!r}")
    return vals


def cmd_continue(args):
    from ..runtime.continuation import continue_analytic, continue_orbit_palc
    from ..runtime.params import Params

    p = Params(d0=args.d0, rm=args.rm, chi=args.chi, **_friction(args))
    if args.to == getattr(p, args.param):
        raise InputError(f"--to must differ from the start value of {args.param} ({args.to})")
    guess = None
    if args.guess:
        guess = _three_numbers(args.guess, "--guess must be three numbers (orbit: x1,y1,y2 after a right-wall impact; "
                                           "analytic: a,Omega,tau1)")
    kw = dict(ds=args.ds, ds_max=max(args.ds, 0.1), max_steps=args.max_steps)
    if args.what == "analytic":
        br = continue_analytic(p, args.param, args.to, guess=guess, **kw)
    else:
        br = continue_orbit_palc(p, args.param, args.to, pattern=args.pattern, guess=guess, **kw)
    name = args.param
    if br.problem == "orbit":
        lines = [f"{name:>9} {'Omega':>9} {'max|mult|':>10}  stable   (pattern {br.pattern})"]
        lines += [f"{pt.p:9.5f} {pt.info['Omega']:9.6f} {pt.info['max_abs_multiplier']:10.4g}  "
                  f"{'yes' if pt.info['stable'] else 'no'}" for pt in br.points]
    else:
        lines = [f"{name:>9} {'a':>9} {'Omega':>9} {'tau1':>9}"]
        lines += [f"{pt.p:9.5f} {pt.x[0]:9.5f} {pt.x[1]:9.6f} {pt.x[2]:9.5f}" for pt in br.points]
    lines.append(f"special points ({len(br.special)}):")
    for s in br.special:
        extra = ""
        if "multipliers" in s.info:
            extra = "  multipliers " + ", ".join(f"{complex(*m):.4f}" for m in s.info["multipliers"])
        lines.append(f"  {s.kind} at {name} = {s.p:.7f}{extra}  {s.note}")
    lines.append(f"end: {br.end}")
    emit(args, dict(br.as_dict(), params=p.as_dict()), "\n".join(lines))
    return 0


def cmd_sweep(args):
    from ..runtime.sweep import Progress, grid, sweep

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
    from ..runtime.sweep import SweepInterrupted

    try:
        rows = sweep(cases, args.method, _friction(args), periods=args.periods, backend=args.backend,
                     scheduler=args.scheduler, progress=None if args.quiet else Progress(f"{args.method} sweep"),
                     threads=args.threads, chunk_size=args.chunk, out=args.out, resume=args.resume,
                     rig=args.setup.rig if args.rig else None,  # SI columns only for a rig sheet
                     integrator=args.integrator)
    except SweepInterrupted as exc:
        print(f"\ninterrupted: {exc}", file=sys.stderr)
        return 130
    from collections import Counter

    counts = Counter(r["status"] for r in rows)
    summary = {"out": args.out, "cases": len(rows), "statuses": dict(counts), "rig_setup": args.setup.as_dict()}
    emit(args, summary, f"wrote {args.out}: {len(rows)} cases; " + ", ".join(f"{k}: {v}" for k, v in counts.items())
         + "\n" + args.setup.describe())
    return 0


def cmd_reproduce(args):
    from ..runtime.reproduce import reproduce

    path = reproduce(args.out, quick=args.quick, log=lambda m: print(m, file=sys.stderr), fmt=args.format or "png")
    emit(args, {"report": str(path)}, f"report: {path}")
    return 0


def cmd_diagnose(args):
    from ..runtime.diagnose import diagnose
    from ..runtime.recording import load_recording

    rec = load_recording(args.recording, args.rig, drop_bad_rows=args.drop_bad_rows)
    _warn(rec.warnings)
    d = diagnose(rec, log=(lambda m: print(m, file=sys.stderr)) if args.verbose else (lambda m: None),
                 plots_dir=args.plots, plots_format=args.format or "png")
    _warn(d["warnings"][len(rec.warnings):])  # those about the calibrated model (runtime/diagnose.unphysical)
    v = d["verdict"]
    lines = [f"verdict: {v['effect']}", f"  {v['explanation']}",
             f"  RMS ({v['group']}, {v.get('units', 'm')}): before {v['rms_before']:.4g}, after {v['rms_after']:.4g}"]
    fr = d["baseline"].get("friction")
    if fr:  # the fit held to the sheet's friction (runtime/baseline._hold_friction_to_sheet)
        p = d["baseline"]["params"]
        lines.append("  friction: fitted with the rig sheet's as a prior (tolerance "
                     f"{fr['tolerance'] * 100:g} %): " + ", ".join(
                         f"{k} {p[k]:.4g} (from the rig sheet {fr['sheet'][k]:.4g}, fitted without it "
                         f"{fr['fitted_without_sheet'][k]:.4g})" for k in FRICTION))
    lines.append("  baseline: " + _baseline_line(d["baseline"]))
    lines.append("where: " + d["mismatch"]["summary"])
    lims = d.get("detection_limits") or {}
    undetermined = {lim["not determinable"] for lim in lims.values() if "not determinable" in lim}
    if v["effect"] in ("none", "unexplained") and undetermined:  # runtime/diagnose.lost_in_noise
        lines.append("  detection limits " + "; ".join(sorted(undetermined)))
    elif v["effect"] in ("none", "unexplained") and lims:
        lines.append("  detection limits (nothing departing from the baseline by more than this, per parameter: the "
                     "size of a new term, or the change of a paper value such as the clearance): " + "; ".join(
            f"{e}: " + ", ".join(f"{k} {x:.2g}" for k, x in lim.items()) for e, lim in lims.items()))
    sc = d.get("simulation_check", {})  # runtime/simulation_check.py
    lines.append("simulation check: " + (sc["summary"] if sc.get("status") == "ok" else sc.get("note", "not run")))
    if sc.get("status") == "ok":
        from ..runtime.simulation_check import mass_line

        lines.append("  " + mass_line(sc["effective_mass"]))
    for c in d["candidates"]:
        if c["applicable"]:
            lines.append(f"  {c['effect']:<22} delta BIC {c['delta_bic']:10.1f}  RMS gain {c['gain'] * 100:6.1f} %  "
                         f"held-out gain {c['cv_gain'] * 100:6.1f} %" + ("  <- accepted" if c["accepted"] else ""))
        else:
            lines.append(f"  {c['effect']:<22} not applicable: {c['note']}")
    emit(args, d, "\n".join(lines))
    return 0


def _baseline_line(b):
    """The calibrated paper model, each parameter with where it comes from (diagnose's baseline.origin)."""
    p, o = b["params"], b.get("origin", {})
    parts = [f"omega {p['omega']:.5g} rad/s ({o.get('omega', '?')})", f"x0 {p['x0'] * 1e3:.4g} mm ({o.get('x0', '?')})",
             f"alpha {p['alpha']:.4g}, beta {p['beta']:.4g}, gamma {p['gamma']:.4g} ({o.get('friction', '?')})"]
    if "rm" in p:
        parts.append(f"rm {p['rm']:.4g}, chi {p['chi']:.4g} ({o.get('rm, chi', '?')})")
    elif "rm, chi" in o:
        parts.append(f"rm, chi {o['rm, chi']}")
    if b.get("clearance_m"):
        parts.append(f"clearance {b['clearance_m'] * 1e3:.4g} mm ({o.get('clearance', '?')})")
    return "; ".join(parts)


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
        from ..runtime.plots import figure_path, plot_identification

        plot = figure_path(args.plot, args.format)
        plot_identification(plot, *model_vs_measurement(rec, fit, fit_omega=not args.rig_frequency), fit)
        fit["plot"] = str(plot)
    m = fit["methods"]
    lines = [f"{'method':>10} {'alpha':>10} {'beta':>10} {'gamma':>10} {'x0 (mm)':>9} {'fit error':>9}"]
    for k in ("paper", "weak_form"):
        f = m[k]
        lines.append(f"{k:>10} {f['alpha']:10.5g} {f['beta']:10.5g} {f['gamma']:10.5g} {f['x0'] * 1e3:9.4f} {f['fit_error']:9.4f}")
    lines.append(f"estimate (weak_form): alpha = {fit['alpha']:.5g}, beta = {fit['beta']:.5g}, gamma = {fit['gamma']:.5g}; "
                 f"omega = {fit['omega_rad_per_s']:.4g} rad/s; {fit['spikes_removed']} spike(s) removed")
    lines.append(_effective_mass_line(rec, fit))
    if "source" in fit:
        lines.append(f"data: {_source_words(fit['source'])}")
    lines += _identified_vs_measured(args, rec, fit)
    emit(args, fit, "\n".join(lines))
    return 0


def _effective_mass_line(rec, fit):
    """The mass the measured natural frequency implies, from each half of the recording (simulation_check)."""
    from ..runtime import heldout
    from ..runtime.simulation_check import mass_line

    sig = heldout.signal(rec, omega=fit["omega_rad_per_s"])
    em = fit["effective_mass"] = heldout.effective_mass(sig, rec.rig.spring_stiffness_N_per_m, rec.rig.primary_mass_kg)
    whole = rec.rig.spring_stiffness_N_per_m / fit["omega_rad_per_s"] ** 2
    # two estimates on purpose: the whole-recording omega (what --write-rig writes) and each half's (the spread)
    return (mass_line(em) + f"; from the whole recording's omega: {whole * 1e3:.3g} g (what --write-rig writes as "
            "primary_mass_kg)")


def _identified_vs_measured(args, rec, fit):
    """The identified model as a rig sheet (--write-rig), simulated on that rig beside the recording's motion."""
    from ..runtime.chain import compare, fitted_sheet

    sheet = fitted_sheet(rec, fit, fit_omega=not args.rig_frequency, recording_name=args.recording)
    lines = []
    if args.write_rig:
        write_atomic(Path(args.write_rig), json.dumps(_clean(sheet), indent=2) + "\n")
        fit["rig_sheet_written"] = args.write_rig
        lines.append(f"wrote the rig sheet {args.write_rig} (fitted: {', '.join(sheet['fitted']['keys'])}); "
                     f"simulate it with `impactdamper simulate --rig {args.write_rig}`")
    try:
        c = compare(rec, fit, sheet)
    except InputError as exc:  # e.g. alpha >= 0: the identified model has no limit cycle to simulate
        fit["model_vs_recording"] = {"error": str(exc)}
        return lines + [f"the identified model cannot be simulated: {exc}"]
    fit["model_vs_recording"] = c
    m, sm = c["measured"], c["simulated"]
    return lines + [f"{'':>10} {'amplitude (mm)':>15} {'frequency (Hz)':>15}",
                    f"{'measured':>10} {m['amplitude_m'] * 1e3:15.4f} {m['frequency_Hz']:15.4f}   (the recording: median cycle, spectral peak)",
                    f"{'simulated':>10} {sm['amplitude_m'] * 1e3:15.4f} {sm['frequency_Hz']:15.4f}   (the identified "
                    f"model, simulate --rig; status {sm['status']})"]


def build_parser():
    ap = Parser(prog="impactdamper", description=__doc__.split("\n")[0] if __doc__ else None)
    ap.add_argument("--debug", action="store_true", help="show tracebacks")
    from .. import __version__

    ap.add_argument("--version", action="version", version=f"impactdamper {__version__}")
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=Parser)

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
    for name in ("solve", "limit-cycle"):  # short analytic commands: see run()
        sub.choices[name].set_defaults(short_lived=True)

    p = _subcommand(sub, "simulate", cmd_simulate, "event-driven simulation of eq. (13) with impacts",
                    "Integrate the oscillator with the impact damper (DOP853 by default, --integrator dp5 for "
                    "Dormand-Prince 5(4); impacts located on the dense output) and measure the steady state over the last part of the run. --rm 0 is the "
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
    p.add_argument("--lyapunov-periods", type=_number("lyapunov-periods", 0), default=1000.0, metavar="N",
                   help="classify the motion after the run (periodic / quasi-periodic / chaotic, largest Lyapunov "
                        "exponent with its 95 %% CI) over N further natural periods (default 1000; 0: skip)")
    _add_integrator(p)
    p.add_argument("--starts", type=_count("starts"), default=0, metavar="N",
                   help="simulate from N starts (limit-cycle, rest, then seeded random states) and list the "
                        "distinct steady states instead")
    g = p.add_argument_group("a simulated recording (needs --rig): the steady motion after --periods, written in "
                             "the recording format with its rig sheet beside it (OUT.json), for diagnose/identify")
    g.add_argument("--write-recording", metavar="OUT.csv", help="write time_s, displacement_m here")
    g.add_argument("--sampling-Hz", dest="sampling_Hz", type=_number("sampling-Hz", 0, lo_open=True), default=2000.0,
                   help="sampling rate, Hz (default 2000)")
    g.add_argument("--seconds", type=_number("seconds", 0, lo_open=True), default=20.0,
                   help="length of the recording, s (default 20)")
    g.add_argument("--noise-m", dest="noise_m", type=_number("noise-m", 0), default=None,
                   help="white sensor noise, standard deviation in m (default 0.1 %% of the motion's half "
                        "peak-to-peak; 0: none, but diagnose measures misfits in units of the noise)")
    g.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")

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
    p = _subcommand(sub, "continue", cmd_continue, "pseudo-arclength continuation with folds and bifurcations",
                    "Follow the analytic two-impact solution or an exact orbit (any impact pattern) in d0, rm or chi "
                    "by pseudo-arclength continuation, around folds. Reports folds (limit points), period doublings "
                    "(a multiplier through -1), Neimark-Sacker points (a complex pair through the unit circle), each "
                    "located to 1e-6 in the parameter, and stops at grazing (an impact at zero relative velocity, or "
                    "the secondary touching a wall between impacts) or where the root stops being valid.",
                    damper=True)
    p.add_argument("--what", choices=["orbit", "analytic"], default="orbit")
    p.add_argument("--param", choices=["d0", "rm", "chi"], default="d0", help="the continued parameter (default d0)")
    p.add_argument("--to", type=_number("to"), required=True, help="continue towards this value of --param")
    p.add_argument("--pattern", default="RL", help="orbit: walls hit in one period, starting with R (default RL)")
    p.add_argument("--guess", help="orbit: x1,y1,y2 after a right-wall impact (default: from the analytic solution); "
                                   "analytic: a,Omega,tau1")
    p.add_argument("--ds", type=_number("ds", 0, lo_open=True), default=0.02, help="first arclength step (default 0.02)")
    p.add_argument("--max-steps", type=_count("max-steps"), default=400)
    p = _subcommand(sub, "sweep", cmd_sweep, "sweep d0 x rm x chi by solve, simulate or orbit; one CSV row per case",
                    "Run many cases and write one CSV row per case (parameters, measures, status). Ranges are "
                    "start:stop:step with stop included, or comma lists. The local backend runs numeric cases in "
                    "parallel threads (numba prange); --backend dask sends chunks of cases to a dask.distributed "
                    "cluster.")
    p.add_argument("--method", choices=["analytic", "numeric", "orbit"], default="numeric")
    p.add_argument("--d0", help="range start:stop:step or list, e.g. 0.2:2.4:0.05 (default: the rig sheet's)")
    p.add_argument("--rm", help="range or list, e.g. 0.08,0.1,0.12,0.15 (default: the rig sheet's)")
    p.add_argument("--chi", help="range or list, e.g. 0.5,0.6,0.7,0.8 (default: the rig sheet's)")
    p.set_defaults(rig_params="ranges")  # --rig (added by _subcommand) may give d0, rm, chi as well
    p.add_argument("--periods", type=_number("periods", 0, lo_open=True), default=400.0,
                   help="natural periods integrated per numeric case; the last quarter is measured (default 400)")
    p.add_argument("--start", default="limit-cycle", help="numeric start(s): limit-cycle, rest, or limit-cycle,rest")
    p.add_argument("--out", required=True,
                   help="CSV file to write; finished cases go to OUT.partial as they finish, OUT is written at the end")
    p.add_argument("--resume", action="store_true",
                   help="continue an interrupted sweep from OUT.partial (same command otherwise): only missing cases run")
    p.add_argument("--chunk", type=_count("chunk"), metavar="N",
                   help="cases per chunk, the unit of work saved at once (default 64 numeric, 16 otherwise)")
    p.add_argument("--backend", choices=["local", "dask"], default="local",
                   help="where the cases run: local (numba threads, the default) or dask (dask.distributed)")
    p.add_argument("--scheduler", help="dask scheduler address for --backend dask")
    p.add_argument("--threads", type=_count("threads"), help="numba threads for the local backend (default: all cores)")
    _add_integrator(p)
    p.add_argument("--quiet", action="store_true", help="no progress bar")

    p = sub.add_parser("diagnose", help="find the physics the model leaves out, from a recording",
                       description="Calibrate the paper's model to a recording piece by piece (between impacts, at "
                                   "impacts), locate where it misfits, test candidate physics (derivation/"
                                   "extensions.py) by BIC with a noise model and held-out data, and say which effect "
                                   "is missing, none, or unexplained. The rig sheet's friction, when it gives one, is a "
                                   "prior on the fit (friction_tolerance); --json's keys: docs/diagnose-output.md.")
    _add_recording(p)
    p.add_argument("--plots", metavar="DIR", help="write the figures recording, residual, where and simulation_check into DIR (and pulses, when an accelerometer's contact is named)")
    _add_format(p)
    p.add_argument("--verbose", action="store_true", help="progress of the fits on stderr")
    _add_json(p, positionals=True)
    p.set_defaults(func=cmd_diagnose)

    p = sub.add_parser("reproduce", help="the paper as a report: report.md with figures and their CSV data",
                       description="Reproduce the paper: Table 1, eq. (11), Figs. 5-6, 9, 10-11 (all chi and rm, with "
                                   "exact orbits and their stability), the conclusions checked one by one, sensitivity "
                                   "to chi, and friction identification (synthetic and real recordings).")
    p.add_argument("--out", default="reproduction", help="output folder (default: reproduction/)")
    p.add_argument("--quick", action="store_true", help="coarse grids: a few minutes on 2 cores")
    _add_format(p)
    _add_json(p)
    p.set_defaults(func=cmd_reproduce)

    p = sub.add_parser("convert", help="convert a published dataset to the recording format",
                       description="Convert a recording of a published dataset into NAME.csv + NAME.json "
                                   "(docs/recording-format.md), keeping the source's attribution in the JSON.")
    p.add_argument("dataset", choices=["colas2019"], help="colas2019: npusteln/stickslip .mat files (Colas et al. 2019)")
    p.add_argument("file", help="the source file, e.g. k168Nm_v4300.mat")
    p.add_argument("--out", required=True, help="output folder")
    _add_json(p, positionals=True)
    p.set_defaults(func=cmd_convert)

    p = sub.add_parser("identify", help="identify alpha, beta, gamma (and x0) from a displacement recording",
                       description="Fit the friction coefficients of eq. (6) to a recording: the paper's method "
                                   "(backward differences at 256 Hz, least squares) and a weak-form fit (de-spiked, "
                                   "Savitzky-Golay velocity, integrated against test functions); the weak-form "
                                   "estimate is reported as alpha, beta, gamma.")
    _add_recording(p)
    p.add_argument("--rig-frequency", action="store_true",
                   help="keep omega = sqrt(k/M) from the rig sheet instead of fitting it")
    p.add_argument("--plot", metavar="FILE", help="plot model against measurement (format from the suffix or --format)")
    _add_format(p)
    p.add_argument("--write-rig", metavar="OUT.json",
                   help="write the recording's rig sheet with the identified friction (and fitted x0, effective mass) "
                        "for `simulate --rig OUT.json` and the other computing commands")
    _add_json(p, positionals=True)
    p.set_defaults(func=cmd_identify)

    from .design import add_parser as add_design

    add_design(sub, _number, _count, _add_json)
    return ap


def main(argv=None):
    ap = build_parser()
    try:
        argv = split_json_eq(sys.argv[1:] if argv is None else list(argv))
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    args = ap.parse_args(argv)
    if _PROGRAM and not getattr(args, "short_lived", False):
        gc.enable()  # run() loads with the collector off; only the short analytic commands finish without it
    if getattr(args, "func", None) is not None:
        from .. import runtime

        if runtime.first_run():
            runtime.prune_caches()
            if sys.stderr.isatty():
                print("compiling the numerical kernels for this version (each command's first run: up to a minute)",
                      file=sys.stderr, flush=True)
    try:
        check_outputs(args)
        apply_rig(args)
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


_PROGRAM = False  # True in the process run() started: it ends when main() returns


def run():
    """The program (console script and `python -m impactdamper`): main() in a process that ends with it.

    Start-up leaves ~10^5 long-lived objects (numba's typing and target registries, scipy) that the
    collector would traverse again and again while they load, and once more in the interpreter's final
    collections at exit. So the collector starts off; main() turns it back on after parsing for every
    command except the short analytic ones (solve, limit-cycle: a few dozen root finds, done without it),
    with full passes made rarer; at exit everything alive is frozen out of the final collections.
    Together about a quarter of a warm `solve`'s wall time (0.64 -> 0.49 s, interleaved runs timed as
    benchmarks/bench.py times start-up); output and exit status unchanged. Not in main() itself, which
    tests call in-process.
    """
    global _PROGRAM
    _PROGRAM = True
    gc.set_threshold(gc.get_threshold()[0], 100, 100)
    gc.disable()
    try:
        code = main()
    finally:
        gc.freeze()
    sys.exit(code)


if __name__ == "__main__":
    run()
