"""Straight-line programs: an ordered list of symbolic assignments, and their exact derivatives.

Substituting an elimination into itself makes expressions explode (and numba's compile time with
them). A program keeps every step a small named expression; its Jacobian is built by the chain
rule, step by step (symbolic forward-mode differentiation), so it is exact and stays small.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp


@dataclass
class Program:
    inputs: tuple  # symbols the program is differentiated with respect to
    params: tuple  # symbols it depends on but is not differentiated for
    steps: list = field(default_factory=list)  # [(symbol, expr)], each using only earlier symbols
    outputs: list = field(default_factory=list)  # [expr]

    def let(self, name: str, expr, **assumptions):
        sym = sp.Symbol(name, real=True, **assumptions)
        self.steps.append((sym, expr))
        return sym

    def substituted(self, exprs):
        """exprs with every step substituted in (only for checks on small programs/evaluation)."""
        subs = {}
        for sym, expr in self.steps:
            subs[sym] = expr.xreplace(subs)
        return [sp.sympify(e).xreplace(subs) for e in exprs]

    def with_jacobian(self) -> "Program":
        """A new program computing the outputs and then d(outputs)/d(inputs), row by row."""
        grads = {}  # symbol -> tuple of derivative symbols/exprs wrt inputs
        steps = []

        def grad_of(expr):
            g = []
            for j, x in enumerate(self.inputs):
                total = sp.diff(expr, x)
                for sym in expr.free_symbols:
                    if sym in grads:
                        dexpr = sp.diff(expr, sym)
                        if dexpr != 0 and grads[sym][j] != 0:
                            total += dexpr * grads[sym][j]
                g.append(total)
            return g

        for sym, expr in self.steps:
            steps.append((sym, expr))
            g = grad_of(expr)
            gsyms = []
            for j, x in enumerate(self.inputs):
                if g[j] == 0:
                    gsyms.append(sp.Integer(0))
                else:
                    d = sp.Symbol(f"d_{sym.name}_d_{x.name}", real=True)
                    steps.append((d, g[j]))
                    gsyms.append(d)
            grads[sym] = tuple(gsyms)
        jac = [grad_of(out) for out in self.outputs]
        return Program(self.inputs, self.params, steps, list(self.outputs) + [j for row in jac for j in row])
