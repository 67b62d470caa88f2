"""The numba backend: a SymPy code printer, common-subexpression elimination, jinja2 templates.

A `Kernel` is one generated function: named scalar arguments (documented, in order), a straight-
line program of assignments, and outputs that are either returned (a scalar or a tuple) or
written into an `out` array. `render_module` turns a list of kernels into the text of one module
in `generated/`, from the template named in its header.
"""
from __future__ import annotations

import hashlib
import pprint
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import jinja2
import sympy as sp
from sympy.printing.pycode import PythonCodePrinter

DERIVATION_DIR = Path(__file__).resolve().parent


class NumbaPrinter(PythonCodePrinter):
    """Plain `math`-module Python that numba compiles in nopython mode. Integer powers print as
    repeated products: faster than pow() in numba, exact for small exponents."""

    def _print_Pow(self, expr, rational=False):
        base, exp = expr.as_base_exp()
        if exp.is_Integer and 1 < abs(int(exp)) <= 4:
            b = self.parenthesize(base, 1000)  # atom-level parentheses
            prod = "*".join([b] * abs(int(exp)))
            return f"({prod})" if exp > 0 else f"(1.0/({prod}))"
        if exp == sp.Rational(1, 2):
            return f"math.sqrt({self._print(base)})"
        if exp == -sp.Rational(1, 2):
            return f"(1.0/math.sqrt({self._print(base)}))"
        return super()._print_Pow(expr, rational=rational)

    def _print_Rational(self, expr):
        return f"({float(expr.p)}/{float(expr.q)})"

    def _print_Integer(self, expr):
        return f"{float(expr)}"


_printer = NumbaPrinter({"fully_qualified_modules": True, "standard": "python3"})


def print_expr(expr) -> str:
    return _printer.doprint(sp.sympify(expr))


@dataclass
class Kernel:
    name: str
    doc: str
    args: list  # [(symbol, description)] in call order
    outputs: list  # output expressions
    steps: list = field(default_factory=list)  # [(symbol, expr)] evaluated before the outputs
    output_shape: tuple | None = None  # None: return; (n,) or (n, m): write into `out`
    output_doc: str = ""

    def lines(self):
        """Python statements computing the outputs, after CSE over steps and outputs together.

        CSE may hoist a subexpression that uses a step's symbol; each replacement is therefore
        emitted just before its first use, after everything it depends on (a dependency order).
        """
        exprs = [e for _, e in self.steps] + list(self.outputs)
        repl, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("_t"), optimizations="basic")
        repl_map = dict(repl)
        order = {s: i for i, (s, _) in enumerate(repl)}
        done = set()
        body = []

        def need(expr):
            for s in sorted((s for s in sp.sympify(expr).free_symbols if s in repl_map), key=order.get):
                if s not in done:
                    done.add(s)
                    need(repl_map[s])
                    body.append(f"{s} = {print_expr(repl_map[s])}")

        nsteps = len(self.steps)
        for (sym, _), expr in zip(self.steps, reduced[:nsteps]):
            need(expr)
            body.append(f"{sym} = {print_expr(expr)}")
        outs = reduced[nsteps:]
        for e in outs:
            need(e)
        return body, [print_expr(e) for e in outs]


def _template_env():
    loader = jinja2.FunctionLoader(lambda name: resources.files("impactdamper.templates").joinpath(name).read_text())
    return jinja2.Environment(loader=loader, undefined=jinja2.StrictUndefined, trim_blocks=True, lstrip_blocks=True)


def derivation_hash() -> str:
    """sha256 over the derivation's source and the templates: what the generated code comes from."""
    h = hashlib.sha256()
    for path in sorted(DERIVATION_DIR.glob("*.py")):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    for tpl in sorted(p.name for p in resources.files("impactdamper.templates").iterdir() if p.name.endswith(".j2")):
        h.update(tpl.encode())
        h.update(resources.files("impactdamper.templates").joinpath(tpl).read_bytes())
    return h.hexdigest()[:16]


def render_module(template: str, title: str, source: str, kernels: list, digest: str, constants=()) -> str:
    """constants: [(name, value, why)], plain Python data the run time reads without SymPy."""
    rendered = []
    for kern in kernels:
        body, outs = kern.lines()
        if kern.output_shape is None:
            ret = outs[0] if len(outs) == 1 else "(" + ", ".join(outs) + ")"
            stores = []
        else:
            shape = kern.output_shape
            idx = [(i,) for i in range(shape[0])] if len(shape) == 1 else [(i, j) for i in range(shape[0]) for j in range(shape[1])]
            stores = [f"out[{', '.join(map(str, ix))}] = {o}" for ix, o in zip(idx, outs)]
            ret = None
        rendered.append(
            {
                "name": kern.name,
                "doc": kern.doc,
                "args": [(str(s), d) for s, d in kern.args] + ([("out", f"output array, shape {kern.output_shape}")] if kern.output_shape else []),
                "body": body,
                "stores": stores,
                "ret": ret,
                "output_doc": kern.output_doc,
            }
        )
    tpl = _template_env().get_template(template)
    text = tpl.render(template=template, title=title, source=source, digest=digest, kernels=rendered,
                      constants=[(n, pprint.pformat(v, width=110, sort_dicts=False), why) for n, v, why in constants])
    return text.rstrip() + "\n"
