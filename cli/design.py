"""`impactdamper design`: which damper to fit (runtime/design.py), from the command line.

SI at this boundary: secondary mass in kg and clearance in m (converted with the rig: rm = m / M,
d0 = d / (2 x0)), or the non-dimensional rm and d0 directly."""
from __future__ import annotations

import math


def _range(text, name):
    from ..runtime.params import InputError

    try:
        parts = [float(v) for v in text.split(":")]
    except ValueError:
        parts = []
    if len(parts) != 2 or not all(math.isfinite(v) for v in parts) or not 0 < parts[0] <= parts[1]:
        raise InputError(f"{name} must be LOW:HIGH with 0 < LOW <= HIGH, got {text!r}")
    return tuple(parts)


def _materials(specs):
    from ..runtime.design import DEFAULT_MATERIALS, Material
    from ..runtime.params import InputError

    if not specs:
        return DEFAULT_MATERIALS
    out = []
    for spec in specs:
        name, _, rest = spec.partition("=")
        try:
            mean, sd = (float(v) for v in rest.split(":"))
        except ValueError:
            raise InputError(f"--material must be NAME=MEAN:SD (e.g. steel-steel=0.7:0.05), got {spec!r}") from None
        out.append(Material(name.strip(), mean, sd))
    return tuple(out)


def add_parser(sub, number, count, add_json):
    p = sub.add_parser(
        "design", help="choose secondary mass, clearance and material robustly, by simulation",
        description="Search secondary mass, clearance and contact material for the smallest high quantile of the "
                    "steady amplitude over the restitution of each material, friction uncertainty and the start "
                    "(event-driven simulations on common random samples; a coarse grid, then refinement where the "
                    "objective is low), verify the winner and the paper's analytic pick on fresh samples, and write "
                    "designs.csv, verification.csv and figures.")
    p.add_argument("--rig", metavar="RIG.json", help="rig sheet JSON (M, k, x0, friction; docs/recording-format.md; e.g. written by "
                                 "`identify --write-rig`); default: the paper's rig and friction, eq. (12)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--secondary-mass", metavar="KG_LO:KG_HI", help="secondary mass range, kg (needs the rig's M)")
    g.add_argument("--rm", metavar="LO:HI", default="0.05:0.2", help="mass ratio range m/M (default 0.05:0.2)")
    g2 = p.add_mutually_exclusive_group()
    g2.add_argument("--clearance", metavar="M_LO:M_HI", help="clearance d range, m")
    g2.add_argument("--d0", metavar="LO:HI", help="d0 = d/(2 x0) range (default: 0.08 to 1 times the simulated "
                                                 "uncontrolled amplitude, 0.2:2.46 on the paper's rig)")
    p.add_argument("--material", action="append", metavar="NAME=MEAN:SD",
                   help="contact material and its restitution distribution (repeatable; default steel-steel=0.7:0.05 "
                        "and aluminium-aluminium=0.6:0.05)")
    p.add_argument("--friction-uncertainty", type=number("friction uncertainty", 0), default=0.10,
                   help="each friction coefficient drawn uniformly within +-this fraction (default 0.10)")
    p.add_argument("--starts", default="rest,limit-cycle", help="starts to expect: rest, limit-cycle or both (default)")
    p.add_argument("--quantile", type=number("quantile", 0, 1, lo_open=True), default=0.95,
                   help="objective: this quantile of the steady amplitude (default 0.95)")
    p.add_argument("--samples", type=count("samples"), default=64, help="common random samples per design (default 64)")
    p.add_argument("--verify-samples", type=count("verify samples"), default=200,
                   help="fresh samples for the verification of the winner (default 200)")
    p.add_argument("--grid", default="5x9", help="coarse grid rm x d0 per material (default 5x9)")
    p.add_argument("--levels", type=int, default=2, help="refinement levels, each halving the spacing (default 2)")
    p.add_argument("--max-impact-speed", type=number("max impact speed", 0, lo_open=True), metavar="M_PER_S",
                   help="constraint: the quantile of the largest impact speed, m/s")
    p.add_argument("--max-impacts-per-s", type=number("max impacts per s", 0, lo_open=True),
                   help="constraint: the quantile of the impact rate, impacts per second")
    p.add_argument("--periods", type=number("periods", 0, lo_open=True), default=400.0,
                   help="natural periods simulated per run; the last quarter is measured (default 400)")
    p.add_argument("--seed", type=int, default=0, help="seed of the samples (verification uses another)")
    p.add_argument("--out", metavar="DIR", help="write designs.csv, verification.csv and figures into DIR; evaluated "
                                            "designs are kept there as they finish, so the same command resumes")
    p.add_argument("--format", choices=["png", "pdf", "svg"], default="png", help="figure format (default png)")
    p.add_argument("--backend", choices=["local", "dask"], default="local",
                   help="where the sample simulations run: local (numba threads, the default) or dask (a cluster)")
    p.add_argument("--scheduler", help="dask scheduler address for --backend dask")
    p.add_argument("--quiet", action="store_true", help="no progress")
    add_json(p)
    p.set_defaults(func=cmd_design)
    return p


def cmd_design(args):
    import sys

    from ..runtime.design import Problem, study
    from ..runtime.design_report import text, to_json, write_outputs
    from ..runtime.params import FRICTION, PAPER_RIG, InputError
    from ..runtime.recording import load_rig
    from ..runtime.rigsetup import setup
    from ..runtime.sweep import Progress
    from .main import emit

    sheet = None
    if args.rig:
        sheet, warnings = load_rig(args.rig)
        for w in warnings:
            print(f"warning: {w}", file=sys.stderr)
        if sheet.friction is None:
            raise InputError(f"{args.rig}: design needs friction {{alpha, beta, gamma}} on the rig sheet "
                             "(`impactdamper identify REC.csv --write-rig OUT.json` fits it)")
    rig_setup = setup({k: None for k in FRICTION}, sheet, args.rig, damper=False)
    rig = rig_setup.rig or PAPER_RIG
    friction = {k: rig_setup.values[k] for k in FRICTION}
    rm_range = (tuple(v / rig.M for v in _range(args.secondary_mass, "--secondary-mass")) if args.secondary_mass
                else _range(args.rm, "--rm"))
    d0_range = (tuple(v / (2 * rig.x0) for v in _range(args.clearance, "--clearance")) if args.clearance
                else _range(args.d0, "--d0") if args.d0 else None)
    try:
        n_rm, n_d0 = (int(v) for v in args.grid.lower().split("x"))
    except ValueError:
        raise InputError(f"--grid must be NxM (e.g. 5x9), got {args.grid!r}") from None
    if n_rm < 1 or n_d0 < 1 or args.levels < 0:
        raise InputError("--grid needs positive counts and --levels >= 0")
    kw = dict(rm_range=rm_range, d0_range=d0_range, materials=_materials(args.material),
              friction_rel=args.friction_uncertainty, starts=tuple(s.strip() for s in args.starts.split(",") if s.strip()),
              quantile=args.quantile, periods=args.periods, rig=rig,
              max_impact_speed=args.max_impact_speed / (rig.x0 * rig.omega) if args.max_impact_speed else None,
              max_impacts_per_tau=args.max_impacts_per_s / rig.omega if args.max_impacts_per_s else None)
    if d0_range is None:
        kw["d0_range"] = Problem(friction=friction, **{**kw, "d0_range": (1.0, 1.0)}).default_d0_range()
    problem = Problem(friction=friction, **kw)
    if not args.quiet:
        print(rig_setup.describe(), file=sys.stderr)
    log = (lambda m: None) if args.quiet else (lambda m: print(m, file=sys.stderr))
    progress = None if args.quiet else (lambda label: Progress(label))
    try:
        result = study(problem, n_samples=args.samples, n_verify=args.verify_samples, seed=args.seed, n_rm=n_rm,
                       n_d0=n_d0, levels=args.levels, progress=progress, backend=args.backend,
                       scheduler=args.scheduler, log=log, store_dir=args.out)
    except KeyboardInterrupt:
        if args.out:
            print(f"interrupted: the designs evaluated so far are kept in {args.out}/evaluations.jsonl; run the same "
                  "command again to resume", file=sys.stderr)
        raise
    data = to_json(result)
    data["rig_setup"] = rig_setup.as_dict()
    if args.out:
        data["files"] = write_outputs(result, args.out, args.format)
    emit(args, data, text(result) + (f"\nwrote {', '.join(data['files'])}" if args.out else ""))
    return 0
