"""Impacts the first detection pass missed, searched for between the impacts it found, with the model's flight.

detect_impacts tests each sample for a velocity jump against a local harmonic background on windows of up to
an eighth of a period each side: with three or four impacts a period, a window holds a neighbour's jump too,
and the local maximum of the statistic belongs to the neighbour (the blind tune half's bc2058, 0.1 % noise:
one impact in eight missed, each a tenth of a metre per second, the secondary's flights across them off by
up to 0.6 m/s). Between two found impacts the primary flies freely (eq. (6)): over a gap, a harmonic motion
whose amplitude and phase the friction changes slowly. Each gap is fitted on its own samples and a velocity
jump is tested at every sample inside it (generalized likelihood ratio, the noise's autocorrelation in its
standard error). A gap whose largest |z| passes GAP_Z, whose jump is one of the velocity (no step of
the acceleration anywhere in the gap fits it clearly better) and leaves the loose mass's flights on both
sides inside the clearance gets the impact and is searched again on both sides. A gap with no such single jump
is tried for two (_best_jump_pair: the loose mass hitting one wall twice before it crosses leaves two jumps of
one sign, and the best single one then sits between them with the wrong sign).
"""
from __future__ import annotations

import math

import numpy as np

from .baseline import CLEARANCE_RANGE
from .impacts import Impacts, secondary_flights

# |dv| / its standard error for an impact found in a gap, chosen on the blind tune halves' 67 displacement
# recordings with a damper: where the simulator put no impact inside, gaps reach 4.4 on the clean ones (noise
# level not a lower bound), 7.9 where a compliant contact or a strong spring bends the flight. At 6 rather
# than 8, 169 more of the simulator's impacts are found (60 on the 21 clean recordings) for 38 more
# detections away from any (9 on contacts, whose contacts the simulator does not list as impacts; 12 on springs).
# Measured again once the background lost its drifting terms (a harmonic motion about a centre at the flights'
# omega): the empty gaps of the tune half 2016-2140's clean displacement recordings reach 3.8-4.3 (bc2054, bc2070,
# bc2072, bc2074; 2.7 at 1 % noise), gaps holding an impact pass 6 in 67 of 76 (bc2054) and 25 of 25 (bc2072)
GAP_Z = 6.0
MARGIN = 3  # samples left out next to each found impact (its time is known to about a sample)
EDGE = 10  # samples: a jump this close to a gap's end is the found impact itself, timed a little off
MAX_ROUNDS = 3
# a gap's jump under this share of the found impacts' median is not taken (the impacts the windows miss
# are a neighbour's size: on the tune halves 0.12-0.74 of the median)
MIN_SHARE = 0.1
# gaps longer than this (periods) are not searched: the drifting harmonic background holds the flight over
# about half a period (the tune halves' missed impacts sit in gaps of 0.46-0.61 periods); longer ones are
# impacts lost in the noise (verdict.impacts_lost) or, on tests/test_diagnose.py's guide drag of mu 0.3, a
# loose mass riding on its guide, whose gaps of 0.61-0.70 periods gave jumps no impact made
MAX_GAP_PERIODS = 0.6
# a velocity jump is taken unless a step of the acceleration fits the gap better by this many noise variances
# (a likelihood ratio of e^4.5): where the two fit alike within the noise, the impact's hypothesis stands
STEP_MARGIN = 9.0
MIN_GAPS_FOR_OMEGA = 40  # fewer gaps: the rig sheet's omega (bc2038, 1 % noise: 8 gaps fitted it 6 % off)
OMEGA_RANGE = (0.75, 1.35)  # of the rig sheet's omega, searched for the flights' own
OMEGA_AGREES = 0.03  # |ln(fitted / sheet's)| within which the sheet's omega is kept
OMEGA_GAPS = 24  # gaps the frequency is fitted on, at most (its cost is paid again by every null-model replicate)
OMEGA_QUANTILE = 0.5  # of the gaps' residuals (each with its best single jump), minimised
# the fitted frequency replaces the sheet's only where it fits the same gaps better in total by this many noise
# variances (a likelihood ratio of e^4.5 for its one parameter, as STEP_MARGIN): the median is flat within the
# noise over gaps of a fifth of a period, and its minimum wanders (the spent held-out half 6553-6677's bc6597:
# 3.2 % low, 3 % past OMEGA_AGREES, though the sheet's fitted those gaps better by 248 noise variances; the
# misplaced single jumps then failed the loose mass's flights and 15 impacts stayed missed). Not also "better in
# most gaps": the spent bc5751, a 6.7 ms contact, fits 84 better in total with 3 % less, worse in most gaps,
# and with the sheet's its contact, named with the fitted one, was left `unexplained` beside a clearance
OMEGA_LR = 9.0


def _gap_background(s, omega):
    """The gap's free flight once the friction's response is taken out: a harmonic motion about a centre
    (1, cos, sin) at the free flights' own frequency (flight_omega). Terms letting its amplitude and phase
    drift (s cos, s sin) would cost a factor of two in the jump's standard error over half a period, and the
    friction's work they took up is in the response already."""
    ws = omega * s
    return np.column_stack([np.ones_like(s), np.cos(ws), np.sin(ws)])


def _jump_columns(s, omega, pos, kind="velocity"):
    """(Q, Ht, nn): an orthonormal basis Q of the gap's background, the columns of a jump of the velocity
    (kind "velocity") or a step of the acceleration ("acceleration") at each sample index `pos` with the
    background projected out (Ht), and their squared norms (nn)."""
    B = _gap_background(s, omega)
    Q, _ = np.linalg.qr(B / np.linalg.norm(B, axis=0))
    ds = np.maximum(s[None, :] - s[pos, None], 0.0)
    H = (np.sin(omega * ds) / omega if kind == "velocity" else (1 - np.cos(omega * ds)) / omega**2).T  # (n, candidates)
    Ht = H - Q @ (Q.T @ H)
    return Q, Ht, np.einsum("ij,ij->j", Ht, Ht)


def _gap_statistic(y, s, omega, noise):
    """(z, index, dv) of the largest velocity jump in y(s) against the gap's free flight (_gap_background)."""
    pos = np.arange(EDGE, len(s) - EDGE)
    if len(pos) == 0:
        return 0.0, None, 0.0
    _, Ht, nn = _jump_columns(s, omega, pos)
    ok = nn > 0
    W = np.where(ok, Ht / np.where(ok, nn, 1.0), 0.0)  # dv = W[:, j] . y
    dv = W.T @ y
    z = dv / np.sqrt(noise.var_columns(W))
    j = int(np.argmax(np.abs(z)))
    return float(z[j]), int(pos[j]), float(dv[j])


def _friction_coefficients(ctx):
    """(c2, a1, b1, c1) of the weak form's eq. (6) for the gaps' friction: from the rig sheet's alpha, beta,
    gamma (nominal) where it gives them, the baseline's fit otherwise. The fit has run its free flights
    across the missed impacts: bc2058's alpha comes out +0.063 where the sheet says -0.060."""
    rig = ctx.rec.rig
    fr, x0 = rig.friction, rig.static_offset_m
    w = ctx.omega_rig
    if fr and x0:
        return 1 / w**2, fr["alpha"] / w, fr["beta"] / (x0 * w**2), fr["gamma"] / (x0**2 * w**3)
    nh = ctx.wf.nh
    return tuple(float(v) for v in ctx.theta[nh:nh + 4])


def _friction_response(y, s, omega, c2, a1, b1, c1):
    """The displacement the baseline's friction (X'' = (offset - X - a1 X' + b1 X'^2 - c1 X'^3) / c2) drives
    over a gap from rest, by variation of constants, with the velocity of the gap's own harmonic fit (the
    smoothed velocity of the whole recording spreads each found impact's jump into the gap)."""
    coef = np.linalg.lstsq(_gap_background(s, omega), y, rcond=None)[0]  # 1, cos, sin
    v = omega * (coef[2] * np.cos(omega * s) - coef[1] * np.sin(omega * s))
    g = (-a1 * v + b1 * v**2 - c1 * v**3) / c2
    dt = s[1] - s[0]
    C = np.cumsum(np.cos(omega * s) * g) * dt
    S = np.cumsum(np.sin(omega * s) * g) * dt
    return (np.sin(omega * s) * C - np.cos(omega * s) * S) / omega


def stuck_samples(ctx):
    """Samples where the mass moves with the belt (stick_slip.stick_phases at the sheet's speed): no free
    flight there, a line."""
    from .stick_slip import stick_phases

    return stick_phases(ctx)[0] if ctx.rec.rig.belt_speed_m_per_s else np.zeros(len(ctx.x), bool)


def _flights_allow(ctx, idx, walls, half):
    """True when the loose mass's flights between impacts at samples idx (walls +1/-1) keep it inside the
    clearance (impacts.secondary_flights): an impact the gap adds must leave both new flights possible."""
    idx = np.asarray(idx, int)
    zeros = np.zeros(len(idx))
    imp = Impacts(t=ctx.t[idx], wall=np.asarray(walls, int), x=ctx.x[idx], v_before=zeros, dv=zeros,
                  dv_sigma=zeros, shape_r=np.zeros(0), shape_block=np.zeros(0, int))
    return bool(secondary_flights(imp, half, t=ctx.t, x=ctx.x)[2].all())


def _gaps(ctx, bounds, longest, stuck):
    """(lo, hi) sample ranges of the gaps between impacts at sample indices `bounds` that hold a free flight
    long enough to test: MARGIN off each end, at most `longest` samples, no stick phase inside."""
    out = []
    for a, b in zip(bounds[:-1], bounds[1:]):
        lo, hi = a + MARGIN, b - MARGIN
        if hi - lo >= 2 * EDGE + 8 and b - a <= longest and not stuck[lo:hi].any():
            out.append((lo, hi))
    return out


def _one_jump_rss(y, s, omega, pos, kind="velocity"):
    """The residual sum of squares of y(s) against the gap's background with the best single velocity jump
    (kind "velocity"; or step of the acceleration, "acceleration") at one of the sample indices `pos`: a gap
    that holds a missed impact fits as well as one that does not."""
    Q, Ht, nn = _jump_columns(s, omega, pos, kind)
    yt = y - Q @ (Q.T @ y)
    gain = np.where(nn > 0, (Ht.T @ yt) ** 2 / np.where(nn > 0, nn, 1.0), 0.0)
    return float(yt @ yt - (gain.max() if len(gain) else 0.0))


def _gap_rss(ctx, gaps, friction, w):
    """Each gap's residual sum of squares (m^2) at natural frequency w (rad/s): its harmonic motion about a
    centre after the friction's response, with its best single velocity jump."""
    w0, x, dt = ctx.omega_rig, ctx.x, ctx.dt
    c2 = friction[0] * (w0 / w) ** 2  # the friction's force over the mass the flights' omega implies
    r = []
    for lo, hi in gaps:
        s = np.arange(hi - lo) * dt
        y = x[lo:hi] - _friction_response(x[lo:hi], s, w, c2, *friction[1:]) if c2 > 0 else x[lo:hi]
        r.append(_one_jump_rss(y, s, w, np.arange(EDGE, len(s) - EDGE, 4)))
    return np.array(r)


def _omega_gaps(gaps):
    """The gaps the frequency is fitted and tested on: at most OMEGA_GAPS, spread over the recording."""
    return [gaps[i] for i in np.unique(np.linspace(0, len(gaps) - 1, OMEGA_GAPS).astype(int))]


def flights_prefer(ctx, gaps, friction, fitted) -> tuple[float, bool]:
    """(drop, taken): how much better (noise variances, summed over the gaps flight_omega used) the fitted
    frequency fits them than the sheet's, and whether it is taken: past OMEGA_AGREES and better by OMEGA_LR."""
    if fitted is None or abs(math.log(fitted / ctx.omega_rig)) < OMEGA_AGREES:
        return 0.0, False
    gaps = _omega_gaps(gaps)
    d = (_gap_rss(ctx, gaps, friction, ctx.omega_rig) - _gap_rss(ctx, gaps, friction, fitted)) / (
        ctx.noise.sigma**2 * ctx.noise.tau)
    drop = float(d.sum())
    return drop, bool(drop > OMEGA_LR)


def flight_omega(ctx, gaps, friction) -> float | None:
    """The free flights' natural frequency (rad/s), fitted on the gaps between the first pass's impacts: the
    omega whose harmonic motion about a centre (after the friction's response), with each gap's best single
    velocity jump allowed, leaves the smallest median residual over the gaps. The gaps' background has no
    term for an error of omega (a frequency 3 % off leaves about 0.4 % of the motion's amplitude over half a
    period, one to four noise sigma at 0.1-0.3 % noise), so the sheet's is checked against the flights (a
    real rig's effective mass moves it by tens of per cent); the baseline's own fit runs its flights across
    the missed impacts (bc2058's omega 4 % low)."""
    w0 = ctx.omega_rig
    if len(gaps) < MIN_GAPS_FOR_OMEGA:
        return None  # not fitted: too few gaps to fit it on
    gaps = _omega_gaps(gaps)

    def score(w):
        return float(np.quantile(_gap_rss(ctx, gaps, friction, w) / [hi - lo for lo, hi in gaps], OMEGA_QUANTILE))

    from scipy.optimize import minimize_scalar

    grid = np.linspace(math.log(OMEGA_RANGE[0]), math.log(OMEGA_RANGE[1]), 9)  # ln(omega / w0), 7.5 % apart
    k = int(np.argmin([score(w0 * math.exp(g)) for g in grid]))
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
    best = minimize_scalar(lambda g: score(w0 * math.exp(g)), bounds=(lo, hi), method="bounded",
                           options={"xatol": 3e-4})
    return float(w0 * math.exp(best.x))


def _jump_beats_any_step(y, s, j, omega, noise):
    """True unless a step of the acceleration at some sample of the gap explains it better than the
    velocity jump at sample j by more than STEP_MARGIN noise variances (a dry drag reversing on the loose
    mass's guide, the loose mass starting to ride there, a stick phase's end): each hypothesis has one
    amplitude and one time. A step's kink is one derivative weaker than a jump's, so the best velocity
    jump sits away from the step it imitates, and a test at the jump's own time
    (impacts.velocity_jump_beats_step) lets it pass: tests/test_diagnose.py's guide drag of mu 0.3 had two
    such impacts added, 0.12-0.15 of the median jump, with the best step elsewhere in the gap fitting
    120-230 noise variances better."""
    margin = STEP_MARGIN * noise.sigma**2 * noise.tau  # (smooth columns see the noise's low-frequency level)
    steps = _one_jump_rss(y, s, omega, np.arange(EDGE, len(s) - EDGE), kind="acceleration")
    return _one_jump_rss(y, s, omega, np.array([j])) < steps + margin


def _pair_gains(c1, d1, c2, d2, G):
    """(gain, ok): the drop of the residual sum of squares from fitting column i of one set and column j of
    another together, for every (i, j), from the columns' products with the data (c1, c2), their squared
    norms (d1, d2) and their cross products G (i, j); ok where the two are not (nearly) collinear."""
    det = d1[:, None] * d2[None, :] - G**2
    ok = det > 1e-12 * d1[:, None] * d2[None, :]
    num = d2[None, :] * c1[:, None] ** 2 - 2 * G * c1[:, None] * c2[None, :] + d1[:, None] * c2[None, :] ** 2
    return np.where(ok, num / np.where(ok, det, 1.0), 0.0), ok


def _best_jump_pair(y, s, omega, noise):
    """((z1, z2), (j1, j2), (dv1, dv2), rss) of the best two velocity jumps in y(s) against the gap's free flight,
    every pair of sample indices tried (the Gram matrix of the jump columns, background projected out), or
    None. Two missed impacts in one gap (the loose mass riding one wall, hitting it again before it crosses:
    the spent held-out half 6049-6173's bc6141, clean, three impacts on one wall 25-28 ms apart, the middle
    two missed) leave no single jump that fits: the best one sits between them with the wrong sign."""
    pos = np.arange(EDGE, len(s) - EDGE)
    if len(pos) < 2:
        return None
    Q, Ht, nn = _jump_columns(s, omega, pos)
    yt = y - Q @ (Q.T @ y)
    G, c = Ht.T @ Ht, Ht.T @ yt
    d = np.diag(G)
    gain, ok = _pair_gains(c, d, c, d, G)
    gain = np.where(np.triu(ok, k=4), gain, -np.inf)  # two jumps at least 4 samples apart: distinct impacts
    if not np.isfinite(gain).any():
        return None
    a, b = np.unravel_index(int(np.argmax(gain)), gain.shape)
    H2 = Ht[:, [a, b]]
    W = H2 @ np.linalg.inv(H2.T @ H2)  # dv = W.T @ y
    dv = W.T @ yt
    z = dv / np.sqrt(noise.var_columns(W))
    return (float(z[0]), float(z[1])), (int(pos[a]), int(pos[b])), (float(dv[0]), float(dv[1])), float(yt @ yt - gain[a, b])


def _jump_and_step_rss(y, s, omega):
    """The residual sum of squares of y(s) against the gap's background with the best velocity jump and the
    best step of the acceleration together (every pair of samples)."""
    pos = np.arange(EDGE, len(s) - EDGE)
    Q, Hj, _ = _jump_columns(s, omega, pos)
    _, Ha, _ = _jump_columns(s, omega, pos, kind="acceleration")
    yt = y - Q @ (Q.T @ y)
    gain, ok = _pair_gains(Hj.T @ yt, np.einsum("ij,ij->j", Hj, Hj), Ha.T @ yt, np.einsum("ij,ij->j", Ha, Ha),
                           Hj.T @ Ha)
    return float(yt @ yt - np.where(ok, gain, 0.0).max())


def _pair_beats_one(y, s, pair, omega, noise):
    """True when two velocity jumps fit the gap better than any single jump, any single step of the
    acceleration, and any jump with a step beside it, each by more than STEP_MARGIN noise variances (a
    second jump must earn its place as the first did; on the tune half's clean bc092, whose loose mass rides
    its walls for a while, a jump beside a real one stood in for the change that riding makes, 9-17 ms from
    any of the simulator's impacts, on 11 of the 33 pairs taken before the jump-and-step rival)."""
    margin = STEP_MARGIN * noise.sigma**2 * noise.tau
    pos = np.arange(EDGE, len(s) - EDGE)
    one = min(_one_jump_rss(y, s, omega, pos), _one_jump_rss(y, s, omega, pos, kind="acceleration"),
              _jump_and_step_rss(y, s, omega))
    return pair[3] + margin < one


def missed_impacts(ctx) -> list:
    """Impacts found in the gaps between the first pass's (ctx.detected): [(sample index, sign of the jump), ...].

    The natural frequency is the rig sheet's where the free flights' own (flight_omega, kept in
    ctx.flight_omega) agrees with it to OMEGA_AGREES, else the flights' own."""
    if getattr(ctx.noise, "lower_bound", False):
        return []  # a z in units of a noise level that is only a lower bound says nothing
    x, dt = ctx.x, ctx.dt
    longest = MAX_GAP_PERIODS * 2 * math.pi / ctx.omega_rig / dt
    friction = _friction_coefficients(ctx)
    stuck = stuck_samples(ctx)
    # a clearance up to the largest the candidates consider: the sheet's may be short (clearance_asymmetry)
    half = CLEARANCE_RANGE[1] * ctx.half_clearance
    wall = {int(p): int(w) for p, w in zip(ctx.detected[0], ctx.detected[1])}  # every gap end's wall
    smallest = MIN_SHARE * float(np.median(np.abs(ctx.imp.dv)))
    found = []
    bounds = sorted(wall)
    gaps = _gaps(ctx, bounds, longest, stuck)
    ctx.flight_omega = flight_omega(ctx, gaps, friction)
    # the rig sheet's where the flights agree with it: the fit scatters by up to 2 % (the loose mass riding
    # on a wall for a while lowers a flight's frequency by sqrt(M / (M + m))), or fit it no better
    ctx.flight_omega_drop, taken = flights_prefer(ctx, gaps, friction, ctx.flight_omega)
    omega = ctx.flight_omega if taken else ctx.omega_rig
    ctx.flight_omega_taken = taken
    c2, a1, b1, c1 = friction[0] * (ctx.omega_rig / omega) ** 2, *friction[1:]
    todo = list(zip(bounds[:-1], bounds[1:]))
    for _ in range(MAX_ROUNDS):
        nxt = []
        for a, b in todo:
            gap = _gaps(ctx, [a, b], longest, stuck)
            if not gap:
                continue  # too short, too long, or the mass sticks in it (no free flight: a line)
            (lo, hi), = gap
            s = np.arange(hi - lo) * dt
            y = x[lo:hi] - _friction_response(x[lo:hi], s, omega, c2, a1, b1, c1) if c2 > 0 else x[lo:hi]
            z, j, dv = _gap_statistic(y, s, omega, ctx.noise)
            if j is None or abs(z) <= GAP_Z:
                continue
            i, w = lo + j, int(np.sign(dv))
            if (abs(dv) >= smallest and _jump_beats_any_step(y, s, j, omega, ctx.noise)
                    and _flights_allow(ctx, [a, i, b], [wall[a], w, wall[b]], half)):
                found.append((i, w))
                wall[i] = w
                nxt += [(a, i), (i, b)]
                continue
            # no single jump that an impact could make: two, each passing GAP_Z in the joint fit?
            pair = _best_jump_pair(y, s, omega, ctx.noise)
            if (pair is None or min(abs(pair[0][0]), abs(pair[0][1])) <= GAP_Z
                    or min(abs(pair[2][0]), abs(pair[2][1])) < smallest or not _pair_beats_one(y, s, pair, omega, ctx.noise)):
                continue
            (i1, i2), (w1, w2) = (lo + pair[1][0], lo + pair[1][1]), (int(np.sign(pair[2][0])), int(np.sign(pair[2][1])))
            if not _flights_allow(ctx, [a, i1, i2, b], [wall[a], w1, w2, wall[b]], half):
                continue  # the loose mass could not have been at those walls then
            found += [(i1, w1), (i2, w2)]
            wall[i1], wall[i2] = w1, w2
            nxt += [(a, i1), (i1, i2), (i2, b)]
        if not nxt:
            break
        todo = nxt
    return found
