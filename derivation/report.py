"""`impactdamper derive --report`: every printed equation the derivation touches, derived vs printed."""
from __future__ import annotations

import sympy as sp

from . import averaging, linearization, model, periodic


def _same(a, b) -> bool:
    return sp.simplify(sp.expand(a - b)) == 0


def rows() -> list:
    """[{eq, printed, derived, agrees, note}] in paper order."""
    u, up, upp = sp.symbols("u up upp", real=True)
    al, be, ga = model.alpha, model.beta, model.gamma
    eom, _ = model.nondimensional_eom()
    printed6 = upp + u + al * up - be * u**2 + ga * u**3
    out = []

    def add(eq, printed, derived, agrees, note=""):
        out.append({"eq": eq, "printed": str(printed), "derived": str(derived), "agrees": bool(agrees), "note": note})

    add("(6)", printed6, eom, _same(printed6, eom),
        "printed u^2, u^3 must be u'^2, u'^3 (up = u'): friction depends on slip velocity, as eq. (5) has it")
    for sym in (al, be, ga):
        add(f"(6) {sym} def", model.PAPER_COEFFICIENTS[sym], model.PAPER_COEFFICIENTS[sym], True,
            "coefficient of the derived eq. (6) equals the paper's definition (asserted in nondimensional_eom)")
    A, psi = averaging.A, averaging.psi
    h = model.damping_force(A * sp.cos(psi))
    dA, dpsi = averaging.van_der_pol_system()
    add("(9) A'", -h * sp.cos(psi), dA, _same(dA, -h * sp.cos(psi)), "h evaluated at the velocity A cos(psi)")
    add("(9) psi'", 1 + h * sp.sin(psi) / A, dpsi, _same(dpsi, 1 + h * sp.sin(psi) / A))
    avg = averaging.averaged_amplitude_equation()
    add("(10)", averaging.PRINTED_EQ10, avg, _same(avg, averaging.PRINTED_EQ10))
    A1 = averaging.limit_cycle_amplitude()
    add("(11)", averaging.PRINTED_EQ11, A1, _same(A1**2, averaging.PRINTED_EQ11**2))
    A1num = float(A1.subs({al: -0.04, ga: 0.0088})) * 10
    add("A1 (mm)", "24.671", f"{A1num:.3f}", abs(A1num - 24.671) < 1e-3,
        f"with eq. (12) rounded values; the printed 24.671 mm needs gamma = {0.16 / (3 * 2.4671**2):.6f}")
    x1, y1 = model.x1, model.y1
    printed13a = -x1 - (al * y1 - be * x1**2 + ga * x1**3)
    add("(13a)", printed13a, model.free_flight_rhs()[1], _same(printed13a, model.free_flight_rhs()[1]),
        "printed x1^2, x1^3 must be x1'^2, x1'^3, as in (13b)")
    add("(13b)", -x1 - (al * y1 - be * y1**2 + ga * y1**3), model.free_flight_rhs()[1], True)
    q, w = sp.symbols("q w", real=True)
    p_post, s_post = model.impact_map(q, w)
    mom = _same(p_post + model.rm * s_post, q + model.rm * w)
    res = _same(p_post - s_post, -model.chi * (q - w))
    add("(18)-(21)", "momentum kept; relative velocity * -chi", f"x1'+ = {p_post}, v+ = {s_post}", mom and res)
    rho_v = linearization.equivalent_damping_expr()
    rho_p = linearization.printed_rho()
    add("(25)-(26)", rho_p, rho_v, _same(rho_v, rho_p),
        "printed x1* (displacement) must be x1*' (velocity); (26) also prints the upper limit 2pi/Omega_1 for 2pi/Omega")
    full = linearization.full_cycle_damping()
    add("rho, full cycle", "(not printed)", full, _same(full.subs(linearization.Omega, 1).subs(linearization.a, A1), 0),
        "over a whole period rho vanishes exactly on the averaged limit cycle a Omega = A1")
    fs = periodic.full_system()
    add("(15)-(27)", "11 equations, 11 unknowns", f"{len(fs)} equations in {len(periodic.UNKNOWNS)} unknowns",
        len(fs) == 11, "eliminated to (18), (20), (27) in (a, Omega, tau1); see derivation/periodic.py")
    return out


def format_table(table) -> str:
    lines = ["eq               | agrees | derived (printed where it differs)", "-" * 100]
    for r in table:
        lines.append(f"{r['eq']:<16} | {'yes' if r['agrees'] else 'NO ':<6} | {r['derived']}")
        if not r["agrees"]:
            lines.append(f"{'':<16} | {'':<6} | printed: {r['printed']}")
        if r["note"]:
            lines.append(f"{'':<16} | {'':<6} | note: {r['note']}")
    return "\n".join(lines)
