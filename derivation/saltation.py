"""Linearization of the impact return map: saltation matrices (Müller 1995; Leine & Nijmeijer 2004).

An impact on a wall is a jump y+ = g(y-) taken where the gap h(y) reaches 0. A perturbation
dy- of the state just before the impact shifts the impact time, so the state just after, seen at
the reference impact time, is dy+ = S dy- with

    S = Dg + (f+ - Dg f-) n^T / (n . f-),     n = grad h, f-/+ = free-flight rhs before/after.

The return map's section is the post-impact state on the right wall (h = 0); a perturbation
taken along the flow onto the section is dy_section = (I - f+ n^T / (n . f+)) dy+.
"""
from __future__ import annotations

import sympy as sp

from . import model

WALLS = {"right": 0, "left": 1}


def _post_impact_state():
    p, s = model.impact_map(model.y1, model.y2)
    return sp.Matrix([model.x1, p, model.x2, s])


def _gap_gradient(wall):
    h = model.wall_gaps()[WALLS[wall]]
    return sp.Matrix([[sp.diff(h, v) for v in model.STATE]])


def _rhs_at(state):
    f = sp.Matrix(model.free_flight_rhs())
    return f.subs(dict(zip(model.STATE, state)), simultaneous=True)


def impact_saltation(wall):
    """4x4 saltation matrix of an impact on `wall`, in the PRE-impact state (x1, y1, x2, y2)."""
    state = sp.Matrix(model.STATE)
    post = _post_impact_state()
    Dg = post.jacobian(state)
    n = _gap_gradient(wall)
    f_minus = _rhs_at(state)
    f_plus = _rhs_at(post)
    return Dg + (f_plus - Dg * f_minus) * n / (n * f_minus)[0, 0]


def section_projection():
    """4x4 projection of a post-impact perturbation along the flow onto the right-wall section.

    In the POST-impact state (x1, y1, x2, y2) on the right wall.
    """
    n = _gap_gradient("right")
    f = sp.Matrix(model.free_flight_rhs())
    return sp.eye(4) - f * n / (n * f)[0, 0]
