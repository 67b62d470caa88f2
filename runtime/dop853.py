"""Event-driven integration of eq. (13) with impacts: DOP853 (Hairer's 8(5,3) pair), numba-compiled.

The same contract as runtime/integrator.py (same arguments, same returns, same modes and status
codes); the physics (right-hand sides, impact map, carried-mode contact force) comes from
generated/oscillator.py. What differs:

- Only the primary (x1, y1) is integrated. Between impacts the secondary's motion is known in
  closed form: in free flight a straight line (free_flight_rhs gives x2' = y2, y2' = 0), when
  carried it sits on the wall (x2 = x1 +- d0, y2 = y1). Half the stage arithmetic of the 4-state
  scheme goes away, and the secondary carries no truncation error.
- The continuous extension is DOP853's 7th-order one (three extra stages, formed only for steps
  that hold a sample or a possible event). Coefficients as in SciPy's dop853_coefficients.
- Wall events: the gap is x1's dense-output polynomial minus a straight line, itself a degree-7
  polynomial in theta. It is written out in powers of theta once per step; a bound on it
  (g0 - sum |g_k| > 0) rules out most steps at once; otherwise a scan of its values and slopes
  finds a sign change or a dip (a minimum below zero: grazing), and a Newton iteration kept
  inside the bracket (bisection when it leaves) locates the root in a few evaluations.
- Carried-mode release (the contact force changes sign) is rare: scan and Illinois regula falsi.

Step control as SciPy's DOP853: error norm from the 5th- and 3rd-order estimates, exponent 1/8.
All quantities non-dimensional (tau = omega t, x / x0).
"""
from __future__ import annotations

import numba
import numpy as np

from ..generated import oscillator as osc
from .integrator import CARRIED_LEFT, CARRIED_RIGHT, EVENT_TOL, chatters, FREE, MAX_EVENTS, MAX_STEPS, NO_DAMPER, OK, \
    STEP_UNDERFLOW

SAMPLES_PER_STEP = 8  # value-and-slope checks of a gap polynomial that the bound does not clear
NEWTON_MAX = 50
DIP_EVALS = 256  # at most this many halvings per sample interval in the search for a shallow dip
MAX_STEP = 0.5  # in tau: >= 12 steps per natural period whatever the tolerance


@numba.njit(cache=True)
def _rhs(mode, x, v, x2, y2, par, K, row):
    """d/dtau of the primary (x1, y1) into K[row]; the secondary's state is passed for the model's sake."""
    if mode == FREE or mode == NO_DAMPER:
        r = osc.free_flight_rhs(x, v, x2, y2, par[0], par[1], par[2])
    else:
        off = par[3] if mode == CARRIED_RIGHT else -par[3]
        r = osc.carried_rhs(x, v, x + off, v, par[0], par[1], par[2], par[4])
    K[row, 0] = r[0]
    K[row, 1] = r[1]


@numba.njit(cache=True)
def _step(mode, x, v, x2, y2, h, par, K):
    """Stages 2-12 of one DOP853 step from (x, v), K[0] = f(x, v) given; x2, y2: the secondary at the
    step's start. Returns the 8th-order (x, v) at t + h and the unscaled 5th- and 3rd-order error
    estimates of each component (the caller scales them). Written out term by term (zero
    coefficients left out), from SciPy's dop853_coefficients."""
    _rhs(mode, x + h * (0.05260015195876773 * K[0, 0]), v + h * (0.05260015195876773 * K[0, 1]), x2 + 0.05260015195876773 * h * y2, y2, par, K, 1)
    _rhs(mode, x + h * (0.0197250569845379 * K[0, 0] + 0.0591751709536137 * K[1, 0]), v + h * (0.0197250569845379 * K[0, 1] + 0.0591751709536137 * K[1, 1]), x2 + 0.0789002279381516 * h * y2, y2, par, K, 2)
    _rhs(mode, x + h * (0.02958758547680685 * K[0, 0] + 0.08876275643042054 * K[2, 0]), v + h * (0.02958758547680685 * K[0, 1] + 0.08876275643042054 * K[2, 1]), x2 + 0.1183503419072274 * h * y2, y2, par, K, 3)
    _rhs(mode, x + h * (0.2413651341592667 * K[0, 0] + -0.8845494793282861 * K[2, 0] + 0.924834003261792 * K[3, 0]), v + h * (0.2413651341592667 * K[0, 1] + -0.8845494793282861 * K[2, 1] + 0.924834003261792 * K[3, 1]), x2 + 0.2816496580927726 * h * y2, y2, par, K, 4)
    _rhs(mode, x + h * (0.037037037037037035 * K[0, 0] + 0.17082860872947386 * K[3, 0] + 0.12546768756682242 * K[4, 0]), v + h * (0.037037037037037035 * K[0, 1] + 0.17082860872947386 * K[3, 1] + 0.12546768756682242 * K[4, 1]), x2 + 0.3333333333333333 * h * y2, y2, par, K, 5)
    _rhs(mode, x + h * (0.037109375 * K[0, 0] + 0.17025221101954405 * K[3, 0] + 0.06021653898045596 * K[4, 0] + -0.017578125 * K[5, 0]), v + h * (0.037109375 * K[0, 1] + 0.17025221101954405 * K[3, 1] + 0.06021653898045596 * K[4, 1] + -0.017578125 * K[5, 1]), x2 + 0.25 * h * y2, y2, par, K, 6)
    _rhs(mode, x + h * (0.03709200011850479 * K[0, 0] + 0.17038392571223998 * K[3, 0] + 0.10726203044637328 * K[4, 0] + -0.015319437748624402 * K[5, 0] + 0.008273789163814023 * K[6, 0]), v + h * (0.03709200011850479 * K[0, 1] + 0.17038392571223998 * K[3, 1] + 0.10726203044637328 * K[4, 1] + -0.015319437748624402 * K[5, 1] + 0.008273789163814023 * K[6, 1]), x2 + 0.3076923076923077 * h * y2, y2, par, K, 7)
    _rhs(mode, x + h * (0.6241109587160757 * K[0, 0] + -3.3608926294469414 * K[3, 0] + -0.868219346841726 * K[4, 0] + 27.59209969944671 * K[5, 0] + 20.154067550477894 * K[6, 0] + -43.48988418106996 * K[7, 0]), v + h * (0.6241109587160757 * K[0, 1] + -3.3608926294469414 * K[3, 1] + -0.868219346841726 * K[4, 1] + 27.59209969944671 * K[5, 1] + 20.154067550477894 * K[6, 1] + -43.48988418106996 * K[7, 1]), x2 + 0.6512820512820513 * h * y2, y2, par, K, 8)
    _rhs(mode, x + h * (0.47766253643826434 * K[0, 0] + -2.4881146199716677 * K[3, 0] + -0.590290826836843 * K[4, 0] + 21.230051448181193 * K[5, 0] + 15.279233632882423 * K[6, 0] + -33.28821096898486 * K[7, 0] + -0.020331201708508627 * K[8, 0]), v + h * (0.47766253643826434 * K[0, 1] + -2.4881146199716677 * K[3, 1] + -0.590290826836843 * K[4, 1] + 21.230051448181193 * K[5, 1] + 15.279233632882423 * K[6, 1] + -33.28821096898486 * K[7, 1] + -0.020331201708508627 * K[8, 1]), x2 + 0.6 * h * y2, y2, par, K, 9)
    _rhs(mode, x + h * (-0.9371424300859873 * K[0, 0] + 5.186372428844064 * K[3, 0] + 1.0914373489967295 * K[4, 0] + -8.149787010746927 * K[5, 0] + -18.52006565999696 * K[6, 0] + 22.739487099350505 * K[7, 0] + 2.4936055526796523 * K[8, 0] + -3.0467644718982196 * K[9, 0]), v + h * (-0.9371424300859873 * K[0, 1] + 5.186372428844064 * K[3, 1] + 1.0914373489967295 * K[4, 1] + -8.149787010746927 * K[5, 1] + -18.52006565999696 * K[6, 1] + 22.739487099350505 * K[7, 1] + 2.4936055526796523 * K[8, 1] + -3.0467644718982196 * K[9, 1]), x2 + 0.8571428571428571 * h * y2, y2, par, K, 10)
    _rhs(mode, x + h * (2.273310147516538 * K[0, 0] + -10.53449546673725 * K[3, 0] + -2.0008720582248625 * K[4, 0] + -17.9589318631188 * K[5, 0] + 27.94888452941996 * K[6, 0] + -2.8589982771350235 * K[7, 0] + -8.87285693353063 * K[8, 0] + 12.360567175794303 * K[9, 0] + 0.6433927460157636 * K[10, 0]), v + h * (2.273310147516538 * K[0, 1] + -10.53449546673725 * K[3, 1] + -2.0008720582248625 * K[4, 1] + -17.9589318631188 * K[5, 1] + 27.94888452941996 * K[6, 1] + -2.8589982771350235 * K[7, 1] + -8.87285693353063 * K[8, 1] + 12.360567175794303 * K[9, 1] + 0.6433927460157636 * K[10, 1]), x2 + 1.0 * h * y2, y2, par, K, 11)
    xn = x + h * (0.054293734116568765 * K[0, 0] + 4.450312892752409 * K[5, 0] + 1.8915178993145003 * K[6, 0] + -5.801203960010585 * K[7, 0] + 0.3111643669578199 * K[8, 0] + -0.1521609496625161 * K[9, 0] + 0.20136540080403034 * K[10, 0] + 0.04471061572777259 * K[11, 0])
    vn = v + h * (0.054293734116568765 * K[0, 1] + 4.450312892752409 * K[5, 1] + 1.8915178993145003 * K[6, 1] + -5.801203960010585 * K[7, 1] + 0.3111643669578199 * K[8, 1] + -0.1521609496625161 * K[9, 1] + 0.20136540080403034 * K[10, 1] + 0.04471061572777259 * K[11, 1])
    _rhs(mode, xn, vn, x2 + h * y2, y2, par, K, 12)
    e5x = 0.01312004499419488 * K[0, 0] + -1.2251564463762044 * K[5, 0] + -0.4957589496572502 * K[6, 0] + 1.6643771824549864 * K[7, 0] + -0.35032884874997366 * K[8, 0] + 0.3341791187130175 * K[9, 0] + 0.08192320648511571 * K[10, 0] + -0.022355307863886294 * K[11, 0]
    e3x = -0.18980075407240762 * K[0, 0] + 4.450312892752409 * K[5, 0] + 1.8915178993145003 * K[6, 0] + -5.801203960010585 * K[7, 0] + -0.4226823213237919 * K[8, 0] + -0.1521609496625161 * K[9, 0] + 0.20136540080403034 * K[10, 0] + 0.02265179219836082 * K[11, 0]
    e5v = 0.01312004499419488 * K[0, 1] + -1.2251564463762044 * K[5, 1] + -0.4957589496572502 * K[6, 1] + 1.6643771824549864 * K[7, 1] + -0.35032884874997366 * K[8, 1] + 0.3341791187130175 * K[9, 1] + 0.08192320648511571 * K[10, 1] + -0.022355307863886294 * K[11, 1]
    e3v = -0.18980075407240762 * K[0, 1] + 4.450312892752409 * K[5, 1] + 1.8915178993145003 * K[6, 1] + -5.801203960010585 * K[7, 1] + -0.4226823213237919 * K[8, 1] + -0.1521609496625161 * K[9, 1] + 0.20136540080403034 * K[10, 1] + 0.02265179219836082 * K[11, 1]
    return xn, vn, e5x, e5v, e3x, e3v


@numba.njit(cache=True)
def _extra_stages(mode, x, v, x2, y2, h, par, K):
    """Stages 14-16 (rows 13-15), needed only by the dense output."""
    _rhs(mode, x + h * (0.056167502283047954 * K[0, 0] + 0.25350021021662483 * K[6, 0] + -0.2462390374708025 * K[7, 0] + -0.12419142326381637 * K[8, 0] + 0.15329179827876568 * K[9, 0] + 0.00820105229563469 * K[10, 0] + 0.007567897660545699 * K[11, 0] + -0.008298 * K[12, 0]), v + h * (0.056167502283047954 * K[0, 1] + 0.25350021021662483 * K[6, 1] + -0.2462390374708025 * K[7, 1] + -0.12419142326381637 * K[8, 1] + 0.15329179827876568 * K[9, 1] + 0.00820105229563469 * K[10, 1] + 0.007567897660545699 * K[11, 1] + -0.008298 * K[12, 1]), x2 + 0.1 * h * y2, y2, par, K, 13)
    _rhs(mode, x + h * (0.03183464816350214 * K[0, 0] + 0.028300909672366776 * K[5, 0] + 0.053541988307438566 * K[6, 0] + -0.05492374857139099 * K[7, 0] + -0.00010834732869724932 * K[10, 0] + 0.0003825710908356584 * K[11, 0] + -0.00034046500868740456 * K[12, 0] + 0.1413124436746325 * K[13, 0]), v + h * (0.03183464816350214 * K[0, 1] + 0.028300909672366776 * K[5, 1] + 0.053541988307438566 * K[6, 1] + -0.05492374857139099 * K[7, 1] + -0.00010834732869724932 * K[10, 1] + 0.0003825710908356584 * K[11, 1] + -0.00034046500868740456 * K[12, 1] + 0.1413124436746325 * K[13, 1]), x2 + 0.2 * h * y2, y2, par, K, 14)
    _rhs(mode, x + h * (-0.42889630158379194 * K[0, 0] + -4.697621415361164 * K[5, 0] + 7.683421196062599 * K[6, 0] + 4.06898981839711 * K[7, 0] + 0.3567271874552811 * K[8, 0] + -0.0013990241651590145 * K[12, 0] + 2.9475147891527724 * K[13, 0] + -9.15095847217987 * K[14, 0]), v + h * (-0.42889630158379194 * K[0, 1] + -4.697621415361164 * K[5, 1] + 7.683421196062599 * K[6, 1] + 4.06898981839711 * K[7, 1] + 0.3567271874552811 * K[8, 1] + -0.0013990241651590145 * K[12, 1] + 2.9475147891527724 * K[13, 1] + -9.15095847217987 * K[14, 1]), x2 + 0.7777777777777778 * h * y2, y2, par, K, 15)


@numba.njit(cache=True)
def _dense_coeffs(x, v, xn, vn, h, K, F):
    """The 7 x 2 coefficients F of the continuous extension (as SciPy's Dop853DenseOutput)."""
    d = xn - x
    F[0, 0] = d
    F[1, 0] = h * K[0, 0] - d
    F[2, 0] = 2.0 * d - h * (K[12, 0] + K[0, 0])
    F[3, 0] = h * (-8.428938276109013 * K[0, 0] + 0.5667149535193777 * K[5, 0] + -3.0689499459498917 * K[6, 0] + 2.38466765651207 * K[7, 0] + 2.117034582445028 * K[8, 0] + -0.871391583777973 * K[9, 0] + 2.2404374302607883 * K[10, 0] + 0.6315787787694688 * K[11, 0] + -0.08899033645133331 * K[12, 0] + 18.148505520854727 * K[13, 0] + -9.194632392478356 * K[14, 0] + -4.436036387594894 * K[15, 0])
    F[4, 0] = h * (10.427508642579134 * K[0, 0] + 242.28349177525817 * K[5, 0] + 165.20045171727028 * K[6, 0] + -374.5467547226902 * K[7, 0] + -22.113666853125306 * K[8, 0] + 7.733432668472264 * K[9, 0] + -30.674084731089398 * K[10, 0] + -9.332130526430229 * K[11, 0] + 15.697238121770845 * K[12, 0] + -31.139403219565178 * K[13, 0] + -9.35292435884448 * K[14, 0] + 35.81684148639408 * K[15, 0])
    F[5, 0] = h * (19.985053242002433 * K[0, 0] + -387.0373087493518 * K[5, 0] + -189.17813819516758 * K[6, 0] + 527.8081592054236 * K[7, 0] + -11.57390253995963 * K[8, 0] + 6.8812326946963 * K[9, 0] + -1.0006050966910838 * K[10, 0] + 0.7777137798053443 * K[11, 0] + -2.778205752353508 * K[12, 0] + -60.19669523126412 * K[13, 0] + 84.32040550667716 * K[14, 0] + 11.99229113618279 * K[15, 0])
    F[6, 0] = h * (-25.69393346270375 * K[0, 0] + -154.18974869023643 * K[5, 0] + -231.5293791760455 * K[6, 0] + 357.6391179106141 * K[7, 0] + 93.40532418362432 * K[8, 0] + -37.45832313645163 * K[9, 0] + 104.0996495089623 * K[10, 0] + 29.8402934266605 * K[11, 0] + -43.53345659001114 * K[12, 0] + 96.32455395918828 * K[13, 0] + -39.17726167561544 * K[14, 0] + -149.72683625798564 * K[15, 0])
    d = vn - v
    F[0, 1] = d
    F[1, 1] = h * K[0, 1] - d
    F[2, 1] = 2.0 * d - h * (K[12, 1] + K[0, 1])
    F[3, 1] = h * (-8.428938276109013 * K[0, 1] + 0.5667149535193777 * K[5, 1] + -3.0689499459498917 * K[6, 1] + 2.38466765651207 * K[7, 1] + 2.117034582445028 * K[8, 1] + -0.871391583777973 * K[9, 1] + 2.2404374302607883 * K[10, 1] + 0.6315787787694688 * K[11, 1] + -0.08899033645133331 * K[12, 1] + 18.148505520854727 * K[13, 1] + -9.194632392478356 * K[14, 1] + -4.436036387594894 * K[15, 1])
    F[4, 1] = h * (10.427508642579134 * K[0, 1] + 242.28349177525817 * K[5, 1] + 165.20045171727028 * K[6, 1] + -374.5467547226902 * K[7, 1] + -22.113666853125306 * K[8, 1] + 7.733432668472264 * K[9, 1] + -30.674084731089398 * K[10, 1] + -9.332130526430229 * K[11, 1] + 15.697238121770845 * K[12, 1] + -31.139403219565178 * K[13, 1] + -9.35292435884448 * K[14, 1] + 35.81684148639408 * K[15, 1])
    F[5, 1] = h * (19.985053242002433 * K[0, 1] + -387.0373087493518 * K[5, 1] + -189.17813819516758 * K[6, 1] + 527.8081592054236 * K[7, 1] + -11.57390253995963 * K[8, 1] + 6.8812326946963 * K[9, 1] + -1.0006050966910838 * K[10, 1] + 0.7777137798053443 * K[11, 1] + -2.778205752353508 * K[12, 1] + -60.19669523126412 * K[13, 1] + 84.32040550667716 * K[14, 1] + 11.99229113618279 * K[15, 1])
    F[6, 1] = h * (-25.69393346270375 * K[0, 1] + -154.18974869023643 * K[5, 1] + -231.5293791760455 * K[6, 1] + 357.6391179106141 * K[7, 1] + 93.40532418362432 * K[8, 1] + -37.45832313645163 * K[9, 1] + 104.0996495089623 * K[10, 1] + 29.8402934266605 * K[11, 1] + -43.53345659001114 * K[12, 1] + 96.32455395918828 * K[13, 1] + -39.17726167561544 * K[14, 1] + -149.72683625798564 * K[15, 1])


@numba.njit(cache=True)
def _dense_eval(F, comp, theta):
    """Continuous extension minus the step's start value, component comp, at theta."""
    s = 1.0 - theta
    return theta * (F[0, comp] + s * (F[1, comp] + theta * (F[2, comp] + s * (F[3, comp] + theta * (
        F[4, comp] + s * (F[5, comp] + theta * F[6, comp]))))))


@numba.njit(cache=True)
def _monomial(F, comp, P):
    """P[0..7]: the same polynomial in powers of theta (P[0] = 0)."""
    for k in range(8):
        P[k] = 0.0
    for i in range(7):
        P[0] += F[6 - i, comp]
        if i % 2 == 0:  # times theta
            for k in range(7, 0, -1):
                P[k] = P[k - 1]
            P[0] = 0.0
        else:  # times (1 - theta)
            for k in range(7, 0, -1):
                P[k] -= P[k - 1]


@numba.njit(cache=True)
def _poly(q, th):
    """Value and slope of sum q_k theta^k (degree 7)."""
    p = q[7]
    d = 0.0
    for k in range(6, -1, -1):
        d = d * th + p
        p = p * th + q[k]
    return p, d


@numba.njit(cache=True)
def _poly_slope(q, th):
    """Slope and curvature of the same polynomial."""
    d1 = 7.0 * q[7]
    d2 = 0.0
    for k in range(6, 0, -1):
        d2 = d2 * th + d1
        d1 = d1 * th + k * q[k]
    return d1, d2


@numba.njit(cache=True)
def _newton_bracketed(q, lo, hi, h, slope):
    """Root of q (slope=False) or of q' (slope=True) in [lo, hi], where it changes sign from + to -
    (value) or - to + (slope); Newton steps, bisection when a step leaves the bracket."""
    x = 0.5 * (lo + hi)
    for _ in range(NEWTON_MAX):
        if slope:
            f, df = _poly_slope(q, x)
            up = f > 0.0  # past the minimum: move hi
        else:
            f, df = _poly(q, x)
            up = f < 0.0  # past the crossing: move hi
        if up:
            hi = x
        else:
            lo = x
        if df != 0.0:
            xn = x - f / df
        else:
            xn = lo - 1.0
        if not (lo < xn < hi):
            xn = 0.5 * (lo + hi)
        if abs(xn - x) * h < 0.1 * EVENT_TOL or (hi - lo) * h < EVENT_TOL:
            return xn
        x = xn
    return x


@numba.njit(cache=True)
def _dip(q, a, b, ga, gb, curv, h):
    """The leftmost point found where q < 0 inside (a, b), both ends >= 0, or -1: halving, left half
    first. A piece is dropped once a bound proves q > 0 on it: min(ends) - curv w^2 / 8 > 0, or a
    slope at an end that leads away from zero faster than the curvature can turn it (q'(a) > curv w / 2
    or q'(b) < -curv w / 2; w the width). Dips shallower than 1e-15, pieces shorter than EVENT_TOL in
    tau, and more than DIP_EVALS halvings are not looked for (a gap within ~1e-12 of zero for a whole
    step is chatter's business)."""
    stack = np.empty((64, 6))
    sa = _poly(q, a)[1]
    sb = _poly(q, b)[1]
    stack[0, 0], stack[0, 1], stack[0, 2], stack[0, 3], stack[0, 4], stack[0, 5] = a, b, ga, gb, sa, sb
    n = 1
    evals = 0
    while n > 0 and evals < DIP_EVALS:
        n -= 1
        a, b, ga, gb, sa, sb = stack[n, 0], stack[n, 1], stack[n, 2], stack[n, 3], stack[n, 4], stack[n, 5]
        w = b - a
        depth = curv * w * w / 8
        if (min(ga, gb) - depth > 0.0 or sa > 0.5 * curv * w or sb < -0.5 * curv * w or depth < 1e-15
                or w * h < EVENT_TOL):
            continue
        m = 0.5 * (a + b)
        gm, sm = _poly(q, m)
        evals += 1
        if gm < 0.0:
            return m
        if n + 2 > stack.shape[0]:
            continue
        stack[n, 0], stack[n, 1], stack[n, 2], stack[n, 3], stack[n, 4], stack[n, 5] = m, b, gm, gb, sm, sb
        n += 1
        stack[n, 0], stack[n, 1], stack[n, 2], stack[n, 3], stack[n, 4], stack[n, 5] = a, m, ga, gm, sa, sm
        n += 1
    return -1.0


@numba.njit(cache=True)
def _gap_root(q, h):
    """Smallest theta in (0, 1] where the gap polynomial q becomes negative, or -1."""
    bound = q[0]
    for k in range(1, 8):
        bound -= abs(q[k])
    if bound > 0.0:
        return -1.0
    ns = SAMPLES_PER_STEP
    curv = 0.0  # bound on |q''| over [0, 1]
    for k in range(2, 8):
        curv += k * (k - 1) * abs(q[k])
    th_prev = 0.0
    g_prev, r_prev = _poly(q, 0.0)
    for j in range(1, ns + 1):
        th = j / ns
        g, r = _poly(q, th)
        lo, hi = -1.0, -1.0
        if g < 0.0:
            lo, hi = th_prev, th
        elif r_prev < 0.0 and r > 0.0:
            # a minimum of the gap inside (th_prev, th): locate it from the slope, test its value
            m = _newton_bracketed(q, th_prev, th, h, True)
            if _poly(q, m)[0] < 0.0:
                lo, hi = th_prev, m
        elif min(g_prev, g) < curv * (th - th_prev) ** 2 / 8:
            # the curvature bound cannot rule out a dip between the samples (two slope changes
            # inside one interval, a near-tangent approach): look for a negative value by halving
            m = _dip(q, th_prev, th, g_prev, g, curv, h)
            if m > 0.0:
                lo, hi = th_prev, m
        if hi > 0.0:
            return _newton_bracketed(q, lo, hi, h, False)
        th_prev, g_prev, r_prev = th, g, r
    return -1.0


@numba.njit(cache=True)
def _contact(mode, x, v, par):
    """Carried modes: the wall force's admissible sign (positive while the secondary is pressed)."""
    off = par[3] if mode == CARRIED_RIGHT else -par[3]
    f = osc.carried_contact_force(x, v, x + off, v, par[0], par[1], par[2], par[4])
    return -f if mode == CARRIED_RIGHT else f


@numba.njit(cache=True)
def _release_root(mode, x, v, F, h, par):
    """Smallest theta in (0, 1] where the contact force changes sign (scan, then Illinois), or -1."""
    ns = SAMPLES_PER_STEP
    a, fa = 0.0, _contact(mode, x, v, par)
    for j in range(1, ns + 1):
        b = j / ns
        fb = _contact(mode, x + _dense_eval(F, 0, b), v + _dense_eval(F, 1, b), par)
        if fb < 0.0:
            side = 0
            for _ in range(200):
                if (b - a) * h < EVENT_TOL:
                    break
                c = (a * fb - b * fa) / (fb - fa) if fb != fa else 0.5 * (a + b)
                if not (a < c < b):
                    c = 0.5 * (a + b)
                fc = _contact(mode, x + _dense_eval(F, 0, c), v + _dense_eval(F, 1, c), par)
                if fc < 0.0:
                    b, fb = c, fc
                    if side == -1:
                        fa *= 0.5
                    side = -1
                else:
                    a, fa = c, fc
                    if side == 1:
                        fb *= 0.5
                    side = 1
            return b
        a, fa = b, fb
    return -1.0


@numba.njit(cache=True)
def integrate(y_init, mode_init, t_end, t_sample0, dt_sample, n_samples, par, rtol, atol, max_step,
              max_events, max_steps, chatter_speed, stop_after=0):
    """Integrate from tau = 0 to t_end; arguments and returns as runtime.integrator.integrate.

    Returns (samples (n_samples x 4) of the state at t_sample0 + k dt_sample, impact times,
    impact walls (+1 right, -1 left, +2/-2 start of carrying, +3/-3 release), closing speeds,
    number of events, final state, final mode, final time, status, steps taken).
    """
    mode = mode_init
    x, v = y_init[0], y_init[1]
    # the secondary: x2 = xs_ref + ys (t - t_ref) in free flight, on the wall when carried
    xs_ref, ys, t_ref = y_init[2], y_init[3], 0.0
    d0 = par[3]
    t = 0.0
    h = min(0.05, max_step)
    K = np.zeros((16, 2))
    F = np.zeros((7, 2))
    P = np.zeros(8)
    q = np.zeros(8)
    samples = np.full((n_samples, 4), np.nan)
    ev_t = np.empty(max_events)
    ev_w = np.empty(max_events, dtype=np.int64)
    ev_v = np.empty(max_events)
    nev = 0
    k_next = 0
    steps = 0
    status = OK
    x2 = xs_ref
    _rhs(mode, x, v, x2, ys, par, K, 0)
    while t < t_end:
        if steps >= max_steps:
            status = MAX_STEPS
            break
        h = min(h, t_end - t, max_step)
        if h < 1e-14:
            if t_end - t < 1e-12:
                break
            status = STEP_UNDERFLOW
            break
        if mode == FREE or mode == NO_DAMPER:
            x2 = xs_ref + ys * (t - t_ref)
        else:
            x2 = x + (d0 if mode == CARRIED_RIGHT else -d0)
        xn, vn, e5x, e5v, e3x, e3v = _step(mode, x, v, x2, ys, h, par, K)
        steps += 1
        sx = atol + rtol * max(abs(x), abs(xn))
        sv = atol + rtol * max(abs(v), abs(vn))
        e5 = (e5x / sx) ** 2 + (e5v / sv) ** 2
        e3 = (e3x / sx) ** 2 + (e3v / sv) ** 2
        err = 0.0 if e5 == 0.0 and e3 == 0.0 else h * e5 / np.sqrt((e5 + 0.01 * e3) * 2.0)
        if not err <= 1.0:
            h *= max(0.2, 0.9 * err ** -0.125) if np.isfinite(err) else 0.2
            continue
        # --- accepted: look for the first event inside the step
        have_dense = False
        theta_ev = -1.0
        which_ev = -1
        if mode == FREE:
            xw = xn - (xs_ref + ys * (t + h - t_ref))
            g0 = osc.wall_gaps(x, x2, d0)[0]  # right gap; the left one is 2 d0 - g0
            # cheap exclusion on the step's end values before any dense output: both gaps must stay
            # clear by more than the motion within the step can close them (rate bound as DP5's)
            r = max(abs(ys - v), abs(ys - vn)) + h * max(abs(K[0, 1]), abs(K[12, 1]))
            if not (min(g0, 2.0 * d0 - g0) > 1.5 * h * r and min(d0 + xw, d0 - xw) > 0.0):
                _extra_stages(mode, x, v, x2, ys, h, par, K)
                _dense_coeffs(x, v, xn, vn, h, K, F)
                have_dense = True
                _monomial(F, 0, P)
                for which in range(2):
                    sgn = 1.0 if which == 0 else -1.0
                    q[0] = g0 if which == 0 else 2.0 * d0 - g0
                    q[1] = sgn * (P[1] - ys * h)
                    for k in range(2, 8):
                        q[k] = sgn * P[k]
                    th = _gap_root(q, h)
                    if th > 0.0 and (theta_ev < 0.0 or th < theta_ev):
                        theta_ev, which_ev = th, which
        elif mode != NO_DAMPER:
            _extra_stages(mode, x, v, x2, ys, h, par, K)
            _dense_coeffs(x, v, xn, vn, h, K, F)
            have_dense = True
            theta_ev = _release_root(mode, x, v, F, h, par)
            which_ev = 0
        t_stop = t + h if theta_ev < 0.0 else t + theta_ev * h
        # samples inside (t, t_stop]
        while k_next < n_samples and t_sample0 + k_next * dt_sample <= t_stop:
            ts = t_sample0 + k_next * dt_sample
            if ts >= t:
                if not have_dense:
                    _extra_stages(mode, x, v, x2, ys, h, par, K)
                    _dense_coeffs(x, v, xn, vn, h, K, F)
                    have_dense = True
                th = (ts - t) / h
                xa = x + _dense_eval(F, 0, th)
                va = v + _dense_eval(F, 1, th)
                samples[k_next, 0] = xa
                samples[k_next, 1] = va
                if mode == FREE or mode == NO_DAMPER:
                    samples[k_next, 2] = xs_ref + ys * (ts - t_ref)
                    samples[k_next, 3] = ys
                else:
                    samples[k_next, 2] = xa + (d0 if mode == CARRIED_RIGHT else -d0)
                    samples[k_next, 3] = va
            k_next += 1
        if theta_ev < 0.0:
            t = t + h
            x, v = xn, vn
            K[0, 0] = K[12, 0]  # first-same-as-last
            K[0, 1] = K[12, 1]
            h *= min(10.0, 0.9 * max(err, 1e-10) ** -0.125)
            continue
        # --- event: located on the dense output (7th order); the state there comes from a real
        # step of theta h (8th order), then one Newton-Taylor correction puts the gap at zero
        he = theta_ev * h
        xe, ve, _, _, _, _ = _step(mode, x, v, x2, ys, he, par, K)
        t = t_stop
        if mode == FREE:
            g = osc.wall_gaps(xe, xs_ref + ys * (t - t_ref), d0)
            rate = (ve - ys) if which_ev == 0 else (ys - ve)
            if rate < 0.0:
                dt_c = -(g[0] if which_ev == 0 else g[1]) / rate
                if abs(dt_c) < 0.01 * he:
                    acc = K[12, 1]
                    xe += dt_c * (ve + 0.5 * acc * dt_c)
                    ve += acc * dt_c
                    t += dt_c
        x, v = xe, ve
        if nev >= max_events:
            status = MAX_EVENTS
            break
        if mode == FREE:
            wall = 1 if which_ev == 0 else -1
            # the secondary exactly on the wall, then the impact law
            closing = (ys - v) if wall == 1 else (v - ys)
            post = osc.impact_map(v, ys, par[4], par[5])
            v, ys = post[0], post[1]
            xs_ref, t_ref = (x + d0 if wall == 1 else x - d0), t
            ev_t[nev], ev_w[nev], ev_v[nev] = t, wall, closing
            nev += 1
            if stop_after > 0 and nev >= stop_after:
                break
            if chatters(ev_t, ev_w, nev, wall, t, v - ys, chatter_speed):  # accumulation (integrator.chatters)
                ys = v
                cm = CARRIED_RIGHT if wall == 1 else CARRIED_LEFT
                if _contact(cm, x, v, par) > 0.0 and nev < max_events:
                    mode = cm
                    ev_t[nev], ev_w[nev], ev_v[nev] = t, 2 * wall, 0.0
                    nev += 1
        else:
            wall = 1 if mode == CARRIED_RIGHT else -1
            mode = FREE  # the wall would have to pull: the secondary leaves with the common velocity
            xs_ref, ys, t_ref = x + (d0 if wall == 1 else -d0), v, t
            ev_t[nev], ev_w[nev], ev_v[nev] = t, 3 * wall, 0.0
            nev += 1
        x2 = xs_ref if mode == FREE else x + (d0 if mode == CARRIED_RIGHT else -d0)
        _rhs(mode, x, v, x2, ys, par, K, 0)
        h = max(h * 0.5, 1e-6)
    y = np.empty(4)
    y[0], y[1] = x, v
    if mode == FREE or mode == NO_DAMPER:
        y[2], y[3] = xs_ref + ys * (t - t_ref), ys
    else:
        y[2], y[3] = x + (d0 if mode == CARRIED_RIGHT else -d0), v
    return samples, ev_t[:nev], ev_w[:nev], ev_v[:nev], nev, y, mode, t, status, steps
