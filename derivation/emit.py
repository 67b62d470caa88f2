"""What is generated, from which derivation, into which file of generated/ (the backend config).

`emit(outdir)` writes every module; `check(outdir)` lists the files that differ from what the
derivation emits now. `impactdamper derive [--check]` calls these.
"""
from __future__ import annotations

import difflib
from pathlib import Path

import sympy as sp

from . import averaging, extensions, linearization, model, periodic, saltation
from .codegen import Kernel, derivation_hash, render_module

TEMPLATE = "numba_module.py.j2"
GENERATED_DIR = Path(__file__).resolve().parent.parent / "generated"

P_DOC = {
    model.alpha: "linear friction coefficient of eq. (6) (negative: self-excited)",
    model.beta: "quadratic friction coefficient of eq. (6)",
    model.gamma: "cubic friction coefficient of eq. (6)",
    model.d0: "half clearance d/(2 x0)",
    model.rm: "mass ratio m/M",
    model.chi: "coefficient of restitution",
}


def _params(*syms):
    return [(s, P_DOC[s]) for s in syms]


def _averaging_module():
    A = averaging.A
    return [
        Kernel("limit_cycle_amplitude", "Eq. (11): amplitude A1 of the uncontrolled limit cycle.",
               _params(model.alpha, model.gamma), [averaging.limit_cycle_amplitude()], output_doc="A1"),
        Kernel("averaged_amplitude_rate", "Eq. (10): dA/dtau of the averaged amplitude equation.",
               [(A, "amplitude")] + _params(model.alpha, model.gamma), [averaging.averaged_amplitude_equation()],
               output_doc="dA/dtau"),
        Kernel("averaged_mean_shift", "First-order mean of u on a cycle of amplitude A (beta term).",
               [(A, "amplitude")] + _params(model.beta), [averaging.averaged_mean_shift()], output_doc="<u>"),
    ]


def _linearization_module():
    L = linearization
    return [
        Kernel("equivalent_damping",
               "Eqs. (25)-(26) (velocity form): rho over [tau_a, tau_b] for x1* = a cos(Omega tau).",
               [(L.a, "Fourier amplitude"), (L.Omega, "frequency"), (L.tau_a, "interval start"),
                (L.tau_b, "interval end")] + _params(model.alpha, model.beta, model.gamma),
               [L.equivalent_damping_expr()], output_doc="rho"),
    ]


def _periodic_module():
    prog = periodic.reduced_program()
    args = [(periodic.a, "Fourier amplitude a"), (periodic.Omega, "frequency Omega"),
            (periodic.tau1, "time of the left-wall impact tau1")] + _params(*periodic.PARAMS)
    jac = prog.with_jacobian()
    n = len(prog.outputs)
    named = dict(prog.steps)
    recovered = [sp.Symbol(nm, real=True) for nm in periodic.RECOVERED]
    assert all(s in named for s in recovered)
    return [
        Kernel("periodic_residual",
               "Residuals of eqs. (18), (20), (27) after eliminating the other 8 unknowns.",
               args, prog.outputs, prog.steps, output_shape=(n,)),
        Kernel("periodic_jacobian",
               "d(residual of eqs. (18), (20), (27)) / d(a, Omega, tau1), exact (chain rule).",
               args, jac.outputs[n:], jac.steps, output_shape=(n, 3)),
        Kernel("recover_unknowns",
               "The eliminated unknowns, in order: " + ", ".join(periodic.RECOVERED) + ".",
               args, recovered, prog.steps, output_shape=(len(recovered),)),
    ]


def _oscillator_module():
    st = [(model.x1, "primary displacement"), (model.y1, "primary velocity"),
          (model.x2, "secondary displacement"), (model.y2, "secondary velocity")]
    fr = _params(model.alpha, model.beta, model.gamma)
    rhs = model.free_flight_rhs()
    jac = [sp.diff(f, s) for f in rhs for s in model.STATE]
    pre_p, pre_s = sp.symbols("pre_primary pre_secondary", real=True)
    return [
        Kernel("free_flight_rhs", "Eq. (13), corrected: d/dtau of the state between impacts.",
               st + fr, list(rhs), output_doc="(x1', y1', x2', y2')"),
        Kernel("free_flight_jacobian", "d(free_flight_rhs)/d(state), row-major 4x4.",
               st + fr, jac, output_shape=(4, 4)),
        Kernel("carried_rhs", "Secondary carried by a wall (after chatter): one mass 1 + rm.",
               st + fr + _params(model.rm), list(model.carried_rhs()), output_doc="(x1', y1', x2', y2')"),
        Kernel("carried_contact_force", "Wall force on a carried secondary, units of k x0.",
               st + fr + _params(model.rm), [model.carried_contact_force()], output_doc="force"),
        Kernel("impact_map", "Velocities after an impact: momentum kept, relative velocity * -chi.",
               [(pre_p, "primary velocity before"), (pre_s, "secondary velocity before")]
               + _params(model.rm, model.chi), list(model.impact_map(pre_p, pre_s)),
               output_doc="(primary velocity after, secondary velocity after)"),
        Kernel("wall_gaps", "Distances to the right and left wall: an impact when one reaches 0.",
               [(model.x1, "primary displacement"), (model.x2, "secondary displacement")] + _params(model.d0),
               list(model.wall_gaps()), output_doc="(gap to right wall, gap to left wall)"),
        Kernel("impact_saltation",
               "Saltation matrix of an impact (either wall: the gap normal cancels), pre-impact state, 4x4.",
               st + fr + _params(model.rm, model.chi), list(saltation.impact_saltation("right")),
               output_shape=(4, 4)),
        Kernel("section_projection",
               "Projection of a post-impact perturbation onto the right-wall section along the flow, 4x4.",
               st + fr, list(saltation.section_projection()), output_shape=(4, 4)),
    ]


def _extensions_module():
    out = []
    for eff in extensions.EFFECTS:
        for name, (args, exprs, doc) in eff.kernels.items():
            out.append(Kernel(f"{eff.id}_{name}", f"{eff.id}: {doc}.", list(args), list(exprs),
                              output_doc=doc))
    return out


def _extensions_constants():
    return [("EFFECT_IDS", tuple(e.id for e in extensions.EFFECTS), "the candidate effects, in the order diagnose tests them"),
            ("EFFECTS", {e.id: {"group": e.group, "physics": e.physics} for e in extensions.EFFECTS},
             "each effect's residual group and what the paper's model leaves out"),
            ("SPRING_ORDERS", tuple(extensions.SPRING_ORDERS), "Chebyshev orders of the spring's correction"),
            ("FRICTION_ORDERS", tuple(extensions.FRICTION_ORDERS), "Chebyshev orders of the friction's correction")]


CONSTANTS = {"extensions.py": _extensions_constants}  # module -> its plain data, beside the kernels

MODULES = {
    "averaging.py": ("Averaged limit cycle of the uncontrolled oscillator (section 2.2).",
                     "derivation/averaging.py", _averaging_module),
    "linearization.py": ("Equivalent linear damping over part of a cycle (section 5.2).",
                         "derivation/linearization.py", _linearization_module),
    "periodic.py": ("Two-impact periodic solution: eliminated 3-equation system (section 5.2).",
                    "derivation/periodic.py", _periodic_module),
    "oscillator.py": ("Equations of motion and impact law for the simulator (section 5.1).",
                      "derivation/model.py, derivation/saltation.py", _oscillator_module),
    "extensions.py": ("Candidate physics the paper's model leaves out (impactdamper diagnose).",
                      "derivation/extensions.py", _extensions_module),
}


def render_all() -> dict:
    digest = derivation_hash()
    files = {"__init__.py": f'# Generated by `impactdamper derive` (derivation hash {digest}). Do not edit.\n'}
    for fname, (title, source, build) in MODULES.items():
        files[fname] = render_module(TEMPLATE, title, source, build(), digest, CONSTANTS.get(fname, list)())
    return files


def emit(outdir: Path = GENERATED_DIR) -> list:
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    written = []
    for fname, text in render_all().items():
        path = outdir / fname
        if not path.exists() or path.read_text() != text:
            tmp = path.with_suffix(".tmp")
            tmp.write_text(text)
            tmp.replace(path)
            written.append(fname)
    return written


def check(outdir: Path = GENERATED_DIR) -> list:
    """[(file, unified diff)] for every generated file that differs from the derivation."""
    outdir = Path(outdir)
    bad = []
    expected = render_all()
    for fname, text in expected.items():
        path = outdir / fname
        have = path.read_text() if path.exists() else ""
        if have != text:
            diff = "".join(difflib.unified_diff(have.splitlines(True), text.splitlines(True),
                                                f"committed/{fname}", f"derived/{fname}", n=1))
            bad.append((fname, diff))
    extra = sorted(p.name for p in outdir.glob("*.py") if p.name not in expected)
    bad.extend((name, "not emitted by the derivation\n") for name in extra)
    return bad
