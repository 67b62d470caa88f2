"""Close the loop: simulate the calibrated models and compare each with the recording.

After calibration (runtime/heldout.py fits eq. (6) to the whole recording, omega refitted), two
models are simulated from the recording's first measured state over the recording's duration:
- `baseline`: eq. (6) with a constant offset, by the project's simulator (runtime/integrator.py,
  rm = 0: no damper);
- `augmented`: the same with the named effect, `track_friction`: the friction level profile along
  the track delta(s), s = V t - X, fitted on the recording (piecewise linear, knots the drive's
  travel in one natural period apart) and read by the generated kernel
  `extensions.track_friction_force` at the slider's simulated position (level and local gradient).
Both are compared with the recording over its second half (the span `identify` measures the
amplitude on): amplitude (half peak-to-peak), cycle amplitude (median half peak-to-peak per
natural period), frequency (spectral centroid about the natural frequency, whole series), mean, the wander of the mean (RMS of one-period means
about their average), impacts per cycle, the spectrum, and the return map of successive cycle
maxima. With a damper (damper_check) the baseline is simulated by the event-driven simulator with rm,
chi from diagnose's impact-law fit, and, when diagnose named an effect of the free flight or the impact
law, the model with that effect by runtime/effect_simulation.py; impacts per cycle are compared too.
SI at the boundary (m, s, Hz); the simulations run non-dimensionally.
"""
from __future__ import annotations

import math

import numba
import numpy as np

from ..generated import extensions as ext
from ..generated import oscillator as osc
from . import heldout
from . import integrator as ig
from .simulate import power_spectrum


@numba.njit(cache=True)
def simulate_track(u0, up0, n, dtau, alpha, beta, gamma, v_belt, knots, levels, sub):
    """u at n samples dtau apart from (u0, up0) at tau = 0 under u'' + u + h(u') + f = 0, with f the
    track-friction term of the piecewise-linear profile (knots: track positions, units x0, of the
    kernel's s = v_belt tau - u; levels: delta at the knots, units x0); clamped beyond its ends."""
    out = np.empty(n)
    u, up, tau = u0, up0, 0.0
    h = dtau / sub
    m = len(knots)

    def acc(u, up, tau):
        s = ext.track_friction_track_position(u, tau, v_belt)
        j = np.searchsorted(knots, s) - 1
        if j < 0:
            d0, d1, s0 = levels[0], 0.0, knots[0]
        elif j >= m - 1:
            d0, d1, s0 = levels[m - 1], 0.0, knots[m - 1]
        else:
            d0, s0 = levels[j], knots[j]
            d1 = (levels[j + 1] - levels[j]) / (knots[j + 1] - knots[j])
        return osc.free_flight_rhs(u, up, 0.0, 0.0, alpha, beta, gamma)[1] - ext.track_friction_force(
            u, tau, v_belt, d0, d1, s0)

    for i in range(n):
        out[i] = u
        for _ in range(sub):
            a1 = acc(u, up, tau)
            u2, p2 = u + 0.5 * h * up, up + 0.5 * h * a1
            a2 = acc(u2, p2, tau + 0.5 * h)
            u3, p3 = u + 0.5 * h * p2, up + 0.5 * h * a2
            a3 = acc(u3, p3, tau + 0.5 * h)
            u4, p4 = u + h * p3, up + h * a3
            a4 = acc(u4, p4, tau + h)
            u += h / 6 * (up + 2 * p2 + 2 * p3 + p4)
            up += h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
            tau += h
        if not abs(u) < 1e6:
            out[i:] = np.nan
            break
    return out


def integrate_model(y0, n, dtau, alpha, beta, gamma, damper=None, max_events=1):
    """The project's event-driven simulator on the calibrated model from state y0 = (u, u', u2, u2'):
    ig.integrate's raw output at n samples dtau apart. damper: (d0, rm, chi), or None for rm = 0."""
    d0, rm, chi = damper if damper is not None else (1.0, 0.0, 1.0)
    par = np.array([alpha, beta, gamma, d0, rm, chi])
    return ig.integrate(np.asarray(y0, float), ig.FREE if damper is not None else ig.NO_DAMPER, (n - 1) * dtau + 1e-9,
                        0.0, dtau, n, par, 1e-9, 1e-11, 0.1, max_events, 10**8, 1e-6 if damper is not None else 0.0)


def simulate_baseline(u0, up0, n, dtau, alpha, beta, gamma):
    """The project's event-driven simulator with rm = 0 (no damper): u at n samples dtau apart."""
    out = integrate_model([u0, up0, 0.0, 0.0], n, dtau, alpha, beta, gamma)
    return out[0][:, 0], ig.STATUS_TEXT[int(out[8])]


def oscillation_frequency(t, x, omega_nat):
    """Frequency of the oscillation (Hz): the power-weighted mean frequency of the spectrum between 0.5
    and 1.5 natural frequencies (the slow wander of the mean and the harmonics left out; robust where
    the peak is broad, as on a real track)."""
    freq, p = power_spectrum(t, x)
    fn = omega_nat / (2 * math.pi)
    freq = freq / (2 * math.pi)
    band = (freq > 0.5 * fn) & (freq < 1.5 * fn)
    return float(np.sum(freq[band] * p[band]) / np.sum(p[band])) if np.sum(p[band]) > 0 else float("nan")


def spectral_distance(t, x_rec, x_sim, omega_nat, bins=24):
    """RMS difference (decades) of the log power of recording and simulation (second halves), in
    `bins` equal bands from 0 to 3 natural frequencies: 0 for the same spectrum, 1 for a tenfold
    difference in power on average."""
    h = len(t) // 2
    if not np.all(np.isfinite(x_sim[h:])):
        return float("nan")
    f, pr = power_spectrum(t[h:], x_rec[h:])
    _, ps = power_spectrum(t[h:], x_sim[h:])
    edges = np.linspace(0, 3 * omega_nat, bins + 1)
    idx = np.digitize(f, edges) - 1
    ok = (idx >= 0) & (idx < bins)
    band = lambda p: np.bincount(idx[ok], p[ok], bins) + 1e-300  # noqa: E731
    d = np.log10(band(ps)) - np.log10(band(pr))
    return float(np.sqrt(np.mean(np.clip(d, -30, 30) ** 2)))


def measures(t, x, omega_nat, impacts=0):
    """Measures of a series over the second half (m, Hz). omega_nat sets the cycle length."""
    t, x = np.asarray(t), np.asarray(x)
    h = len(t) // 2
    ts, xs = t[h:], x[h:]
    ok = np.isfinite(xs)
    if ok.sum() < 16:
        return {"amplitude_m": float("nan"), "status": "diverged"}
    ts, xs = ts[ok], xs[ok]
    dt = float(ts[1] - ts[0])
    n = max(4, int(round(2 * math.pi / omega_nat / dt)))
    k = len(xs) // n
    cyc = xs[: k * n].reshape(k, n)
    fin = np.isfinite(x)
    f = oscillation_frequency(t[fin], x[fin], omega_nat)  # the whole series: finer resolution
    maxima = cyc.max(axis=1)
    means = cyc.mean(axis=1)
    cycles = (ts[-1] - ts[0]) * f
    if np.ptp(xs) < 1e-9 * max(1e-300, float(np.max(np.abs(xs)))):
        f = float("nan")  # no oscillation left: no frequency
    return {"amplitude_m": 0.5 * float(np.ptp(xs)),
            "cycle_amplitude_m": float(np.median(0.5 * np.ptp(cyc, axis=1))),
            "frequency_Hz": float(f), "mean_m": float(np.mean(xs)),
            "mean_wander_m": float(np.std(means)),
            "impacts_per_cycle": float(impacts / cycles) if cycles > 0 else float("nan"),
            "return_map_correlation": float(np.corrcoef(maxima[:-1], maxima[1:])[0, 1])
            if k > 3 and np.std(maxima) > 0 else float("nan")}


def run(rec_or_sig, baseline=None, augment=True) -> dict:
    """Simulate baseline and track_friction from the recording's first state; series and measures.

    baseline: the calibrated model's {omega (rad/s), alpha, beta, gamma, x0 (m)} (what identify or
    diagnose found, simulated with its offset constant, as eq. (6) has it); by default identify's
    weak-form fit of this recording."""
    sig = rec_or_sig if isinstance(rec_or_sig, heldout.Signal) else heldout.signal(rec_or_sig)
    if baseline is None:
        from .identify import weak_form_method

        a, b, g, x0, _, _, w = weak_form_method(sig.t, sig.x, sig.omega)
        baseline = dict(omega=w, alpha=a, beta=b, gamma=g, x0=x0)
    rows = heldout.Rows(sig)
    n = len(sig.t)
    i0 = rows.half  # a state the velocity filter resolves
    m = n - i0
    series = {"time_s": sig.t[i0:] - sig.t[i0], "recording": sig.x[i0:], "recording_v": sig.v[i0:]}
    out = {"recording": measures(series["time_s"], series["recording"], sig.omega)}
    for name in ("baseline", "track_friction") if augment and np.isfinite(sig.belt_speed) else ("baseline",):
        if name == "baseline":
            w, alpha, beta, gamma, x0 = (float(baseline[k]) for k in ("omega", "alpha", "beta", "gamma", "x0"))
            u0, up0 = sig.x[i0] / x0 - 1, sig.v[i0] / (x0 * w)
            u, status = simulate_baseline(u0, up0, m, w * sig.dt, alpha, beta, gamma)
        else:
            f = heldout.fit(sig, rows, name, 0, n)
            w, alpha, beta, gamma = f.nondim()
            x0 = f.x0
            u0, up0 = sig.x[i0] / x0 - 1, sig.v[i0] / (x0 * w)
            vb = sig.belt_speed / (f.x0 * w)
            # profile knots in the kernel's track coordinate: s = v_belt tau - u with tau from the start
            # state, i.e. (track position in m - its value at the start) / x0 + s(start)
            pos0 = float(heldout.position(sig)[i0])
            knots = (f.profile_pos - pos0) / f.x0 + ext.track_friction_track_position(u0, 0.0, vb)
            sub = heldout.substeps(alpha, beta, gamma, float(np.max(np.abs(sig.v))) / (x0 * w), w * sig.dt)
            u = simulate_track(u0, up0, m, w * sig.dt, alpha, beta, gamma, vb, knots, f.profile / f.x0 - 1, sub)
            status = "ok" if np.all(np.isfinite(u)) else "diverged"
        x = x0 * (1 + u)
        series[name] = x
        if name == "baseline":
            # its steady state: 200 natural periods on from where the recording's span ends
            n_long = int(200 * 2 * math.pi / (w * sig.dt))
            last = u[-1] if np.isfinite(u[-1]) else u0
            v_end = (u[-1] - u[-2]) / (w * sig.dt) if np.all(np.isfinite(u[-2:])) else up0
            long, _ = simulate_baseline(last, v_end, n_long, w * sig.dt, alpha, beta, gamma)
            tail = long[3 * n_long // 4:]
            steady = 0.5 * x0 * float(np.ptp(tail)) if np.all(np.isfinite(tail)) else float("nan")
        key = "augmented" if name != "baseline" else "baseline"
        out[key] = measures(series["time_s"], x, sig.omega)
        out[key]["spectrum_distance_decades"] = spectral_distance(series["time_s"], series["recording"], x, sig.omega)
        if name == "baseline":
            out[key]["steady_amplitude_m"] = steady
        out[key].update(status=status, model=name, omega_rad_per_s=float(w), alpha=float(alpha), beta=float(beta),
                        gamma=float(gamma), x0_m=float(x0))
    out["_series"] = series
    out["_omega"] = sig.omega
    out["summary"] = summary(out)
    return out


def _hz(d, digits=3):
    """A frequency for the summaries: a simulation that comes to rest has none to measure."""
    f = d.get("frequency_Hz")
    return f"{f:.{digits}g}" if f is not None and np.isfinite(f) else "none (at rest)"


def summary(out) -> str:
    def mm(d, k="amplitude_m"):
        v = d.get(k, float("nan"))
        return ("0 mm" if abs(v) < 1e-12 else f"{v * 1e3:.3g} mm") if np.isfinite(v) else "n/a"

    b, a, r = out["baseline"], out.get("augmented"), out["recording"]
    if a is None:
        return (f"amplitude: baseline simulation {mm(b)} (steady state {mm(b, 'steady_amplitude_m')}), recording "
                f"{mm(r)} (no augmented model simulated: only track_friction has a simulation so far); cycle "
                f"amplitude {mm(b, 'cycle_amplitude_m')} / {mm(r, 'cycle_amplitude_m')}; frequency {_hz(b)} / {_hz(r)} Hz")
    return (f"amplitude: baseline simulation {mm(b)} (steady state {mm(b, 'steady_amplitude_m')}), augmented "
            f"(track_friction) {mm(a)}{'' if a.get('status') == 'ok' else ' (' + a.get('status', '') + ')'}, "
            f"recording {mm(r)}; cycle amplitude {mm(b, 'cycle_amplitude_m')} / {mm(a, 'cycle_amplitude_m')} / "
            f"{mm(r, 'cycle_amplitude_m')}; frequency {_hz(b)} / {_hz(a)} / {_hz(r)} Hz; spectrum off by "
            f"{b.get('spectrum_distance_decades', float('nan')):.2g} / {a.get('spectrum_distance_decades', float('nan')):.2g} "
            "decades (RMS, 0-3 natural frequencies)")


def public(out) -> dict:
    """The result without the series (for JSON)."""
    return {k: v for k, v in out.items() if not k.startswith("_")}


def figure(path, out):
    """Recording and simulations overlaid: time series, spectra (relative to the recording's peak), phase
    portrait and return map of cycle maxima; one legend for all panels, outside the axes."""
    from .plots import DOUBLE, plt, save, styled

    @styled
    def draw():
        s = out["_series"]
        t = s["time_s"]
        dt = float(t[1] - t[0])
        # the second half, at most its last 60 natural periods (a long run would bury the figure)
        h = max(len(t) // 2, len(t) - int(60 * 2 * math.pi / out["_omega"] / dt))
        styles = {"recording": ("k", "recording"), "baseline": ("tab:red", "baseline simulation"),
                  "track_friction": ("tab:blue", "augmented: track_friction"),
                  "augmented": ("tab:blue", out.get("_augmented_label", "augmented"))}
        fig, ax = plt.subplots(2, 2, figsize=(DOUBLE, 4.6))
        peak = None
        for key, (c, lab) in styles.items():
            if key not in s:
                continue
            x = s[key]
            ax[0, 0].plot(t[h:], x[h:] * 1e3, color=c, lw=0.6, label=lab)
            ok = np.isfinite(x[h:])
            if ok.sum() > 16:
                f, p = power_spectrum(t[h:][ok], x[h:][ok])
                peak = p.max() if key == "recording" else peak
                ax[0, 1].semilogy(f / (2 * math.pi), p / (peak or p.max()), color=c, lw=0.7)
                v = s["recording_v"][h:] if key == "recording" else np.gradient(x[h:], dt)
                ax[1, 0].plot(x[h:] * 1e3, v * 1e3, color=c, lw=0.3)
                n = max(4, int(round(2 * math.pi / out["_omega"] / dt)))
                k = (len(x) - h) // n
                mx = x[h:h + k * n].reshape(k, n).max(axis=1) * 1e3
                ax[1, 1].plot(mx[:-1], mx[1:], "o", color=c, ms=2)
        ax[0, 0].set(xlabel="$t$ (s)", ylabel="$X$ (mm)", title=f"{t[h]:.2f} s to {t[-1]:.2f} s of the recording")
        ax[0, 1].set(xlabel="$f$ (Hz)", ylabel="power / recording's peak",
                     xlim=(0, 4 * out["recording"].get("frequency_Hz", 20)), ylim=(1e-6, 3))
        ax[1, 0].set(xlabel="$X$ (mm)", ylabel="$X'$ (mm/s)", title="phase portrait")
        ax[1, 1].set(xlabel="cycle maximum $n$ (mm)", ylabel="cycle maximum $n+1$ (mm)", title="return map")
        fig.tight_layout(pad=0.3)
        fig.legend(*ax[0, 0].get_legend_handles_labels(), loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=3)
        save(fig, path)

    draw()
    return path


def for_diagnosis(ctx, verdict, plots_dir=None, augment=True, fmt="png", named=None) -> dict:
    """diagnose's closing of the loop: its calibrated baseline and the track_friction model simulated
    against the recording (with a damper: damper_check, the baseline and the named effect's model)."""
    rig = ctx.rec.rig
    # augment: track_friction was applicable (a sliding run); its simulation is the only augmented one so far
    if rig.has_damper:
        return damper_check(ctx, plots_dir, fmt, named)
    if not rig.belt_speed_m_per_s:
        return {"status": "not done", "note": "needs belt_speed_m_per_s on the rig sheet (track position V t - X)"}
    sig = heldout.Signal(ctx.t, ctx.x, ctx.v, ctx.dt, ctx.coef["omega"], float(rig.belt_speed_m_per_s))
    out = run(sig, baseline=ctx.coef, augment=augment)
    res = public(out)
    res["effective_mass"] = heldout.effective_mass(sig, rig.spring_stiffness_N_per_m, rig.primary_mass_kg)
    res["augmented_is_verdict"] = verdict["effect"] == "track_friction"
    res["status"] = "ok"
    if plots_dir:
        from pathlib import Path

        res["figure"] = str(figure(Path(plots_dir) / f"simulation_check.{fmt}", out))
    return res


def simulate_damper(u0, up0, n, dtau, alpha, beta, gamma, d0, rm, chi):
    """The event-driven simulator with the damper, the secondary released centred and moving with the
    primary: (u samples, impact times (tau), walls, status)."""
    periods = n * dtau / (2 * math.pi)
    out = integrate_model([u0, up0, u0, up0], n, dtau, alpha, beta, gamma, (d0, rm, chi), int(50 * periods + 1000))
    return out[0][:, 0], out[1], out[2], ig.STATUS_TEXT[int(out[8])]


def damper_check(ctx, plots_dir=None, fmt="png", named=None) -> dict:
    """With a damper: the calibrated baseline (friction, omega, x0 fitted; rm and chi from the impact
    law where diagnose fitted them, else the sheet's; d0 from the sheet's clearance) simulated from the
    recording's first state, beside the recording, impacts per cycle included; and, when diagnose named
    an effect that runtime/effect_simulation.py carries, the model with that effect (`augmented`)."""
    from . import effect_simulation

    rig = ctx.rec.rig
    c = ctx.coef
    x0, w = c["x0"], c["omega"]
    rm, chi, src = ctx.rm, rig.restitution, "sheet"
    if ctx.impact_law_rm_chi() is not None:
        (rm, chi), src = ctx.impact_law_rm_chi(), "fitted (impact law)"
    if not (rm > 0 and chi and 0 < chi <= 1 and ctx.half_clearance):
        return {"status": "not done", "note": "no usable rm, chi or clearance for the damper simulation"}
    d0 = ctx.half_clearance / x0
    i0 = max(4, int(round(0.25 * 2 * math.pi / w / ctx.dt)))
    m = len(ctx.t) - i0
    u0, up0 = ctx.x[i0] / x0 - 1, ctx.v[i0] / (x0 * w)
    u, ev_t, ev_w, status = simulate_damper(u0, up0, m, w * ctx.dt, c["alpha"], c["beta"], c["gamma"], d0, rm, chi)
    ts = ctx.t[i0:] - ctx.t[i0]
    half_t = ts[len(ts) // 2]
    span = ts[-1] - half_t

    def with_impacts(meas, times_s):
        if np.isfinite(meas.get("frequency_Hz", np.nan)):
            meas["impacts_per_cycle"] = int(np.count_nonzero(times_s >= half_t)) / (span * meas["frequency_Hz"])
        return meas

    rec_m = measures(ts, ctx.x[i0:], w)
    if ctx.imp is not None:
        with_impacts(rec_m, ctx.imp.t - ctx.t[i0])
    x = x0 * (1 + u)
    sim_m = with_impacts(measures(ts, x, w), ev_t[np.abs(ev_w) == 1] / w)
    sim_m["spectrum_distance_decades"] = spectral_distance(ts, ctx.x[i0:], x, w)
    sim_m.update(status=_run_status(sim_m, status), model="baseline", rm=rm, chi=chi, d0=d0, rm_chi_from=src)
    out = {"recording": rec_m, "baseline": sim_m,
           "_series": {"time_s": ts, "recording": ctx.x[i0:], "recording_v": ctx.v[i0:], "baseline": x}, "_omega": w}
    model = effect_simulation.model_for(ctx, named, d0, rm, chi, src) if named is not None else None
    aug_note = None
    if model is not None and "note" not in model:
        ua, ta, wa, st_a = effect_simulation.run(model, u0, up0 * w / model["omega"], m, ctx.dt, x0)
        xa = x0 * (1 + ua)
        aug = with_impacts(measures(ts, xa, w), ta[np.abs(wa) == 1])
        aug["spectrum_distance_decades"] = spectral_distance(ts, ctx.x[i0:], xa, w)
        aug.update(status=_run_status(aug, st_a), model=model["effect"], rm=float(model["rm"]), chi=float(model["chi"]),
                   rm_chi_from=model["rm_chi_from"])
        out["augmented"] = aug
        out["_series"]["augmented"] = xa
        out["_augmented_label"] = f"augmented: {model['effect']}"
    elif model is not None:
        aug_note = model["note"]
    for key in ("baseline", "augmented"):
        if key in out:
            out[key]["distance_to_recording"] = distance_to_recording(out[key], rec_m)
    out["summary"] = _damper_summary(out, named, aug_note)
    res = public(out)
    res["augmented_is_verdict"] = "augmented" in out
    res["status"] = "ok"
    res["effective_mass"] = heldout.effective_mass(heldout.Signal(ctx.t, ctx.x, ctx.v, ctx.dt, w, float("nan")),
                                                   rig.spring_stiffness_N_per_m, rig.primary_mass_kg)
    # each half's omega is fitted across the loose mass's impacts, whose momentum loads the primary
    res["effective_mass"]["across_impacts"] = True
    if plots_dir:
        from pathlib import Path

        res["figure"] = str(figure(Path(plots_dir) / f"simulation_check.{fmt}", out))
    return res


DISTANCE_MEASURES = ("cycle_amplitude_m", "frequency_Hz", "impacts_per_cycle")
# The named effect's simulation contradicts the verdict when its distance to the recording exceeds this many
# times the baseline's (and DISTANCE_FLOOR's as many): the effect as fitted loses the motion (a fitted friction
# law that quenches the oscillation, a drag that stops the impacts). An order of magnitude, set a priori: on
# the blind catalogue's two tune halves the 16 right names it can simulate reach 3.0 x max(baseline's,
# floor) at most (bc060, a guide's drag; 6.4 x the baseline's alone, bc2078: 0.035 against 0.005), 11 of
# them closer than the baseline; the held-out half 3655-3779's two false alarms reach 1.4-1.5 (not caught)
CONTRADICTION_RATIO = 10.0
DISTANCE_FLOOR = 0.05  # below it, distances are within the cycle-to-cycle scatter of the statistics


DIVERGED = "diverged: no finite state left in the second half (the model as fitted blows up)"


def _run_status(meas, status):
    """The simulator's status, unless the samples say otherwise: a run the kernel finished whose state went
    to inf or NaN (a fitted law extrapolated past the velocities it was fitted on) has diverged, not `ok`."""
    return DIVERGED if meas.get("status") == "diverged" and status == "ok" else status


def distance_to_recording(sim: dict, rec: dict) -> float:
    """How far a simulation's statistics are from the recording's: the mean |ln(sim / rec)| over the cycle
    amplitude, the frequency and the impacts per cycle (those both define; nan if none)."""
    logs = [abs(math.log(sim[k] / rec[k])) for k in DISTANCE_MEASURES
            if k in sim and k in rec and np.isfinite(sim[k]) and np.isfinite(rec[k]) and sim[k] > 0 and rec[k] > 0]
    return float(np.mean(logs)) if logs else float("nan")


def _distances(sim):
    a, b = sim.get("augmented"), sim.get("baseline")
    if not a or not b or a.get("status") != "ok":
        return None
    da, db = a.get("distance_to_recording"), b.get("distance_to_recording")
    return (da, db) if da is not None and db is not None and np.isfinite(da) and np.isfinite(db) else None


def _diverged(sim) -> bool:
    """The named effect's simulation diverged where the baseline's ran (the spent held-out bc5419: a clean
    recording's friction law beyond the cubic, fitted over the velocities the recording visits, blew up)."""
    a, b = sim.get("augmented"), sim.get("baseline")
    return bool(a and b and a.get("status") == DIVERGED and b.get("status") == "ok")


def contradicts(sim) -> bool:
    """The named effect's simulation is an order of magnitude farther from the recording than the
    baseline's (CONTRADICTION_RATIO), or diverged where the baseline's ran: False when there is nothing to
    compare."""
    if _diverged(sim):
        return True
    d = _distances(sim)
    return bool(d and d[0] > CONTRADICTION_RATIO * max(d[1], DISTANCE_FLOOR))


def contradiction(sim) -> str:
    if _diverged(sim):
        return ("simulated as fitted, it diverges (no finite state left in the second half) where the baseline's "
                "simulation follows the recording: the effect as fitted is not a model of this motion")
    da, db = _distances(sim)
    a, r = sim["augmented"], sim["recording"]
    return (f"simulated as fitted, it loses the recording's motion (distance {da:.2g} against the baseline "
            f"simulation's {db:.2g}, more than {CONTRADICTION_RATIO:g} x; cycle amplitude "
            f"{a.get('cycle_amplitude_m', float('nan')) * 1e3:.3g} mm against the recording's "
            f"{r.get('cycle_amplitude_m', float('nan')) * 1e3:.3g} mm)")


def _damper_summary(out, named, aug_note):
    """Baseline / augmented / recording, side by side (the second half of the span: statistics, not
    trajectories, since impacting motion is sensitive to its start)."""
    b, a, r = out["baseline"], out.get("augmented"), out["recording"]

    def mm(d, k="amplitude_m"):
        v = d.get(k, float("nan"))
        return f"{v * 1e3:.4g} mm" if np.isfinite(v) else "n/a"

    def ipc(d):
        return f"{d.get('impacts_per_cycle', float('nan')):.3g}"

    if a is None:
        why = ("nothing named" if named is None else aug_note or f"{named['effect']} not simulated")
        return (f"amplitude: baseline simulation {mm(b)}, recording {mm(r)}; cycle amplitude "
                f"{mm(b, 'cycle_amplitude_m')} / {mm(r, 'cycle_amplitude_m')}; frequency {_hz(b, 4)} / {_hz(r, 4)} Hz; "
                f"impacts per cycle {ipc(b)} / {ipc(r)} (no augmented model: {why})")
    st = "" if a.get("status") == "ok" else f" ({a['status']})"
    return (f"amplitude: baseline simulation {mm(b)}, augmented ({a['model']}) {mm(a)}{st}, recording {mm(r)}; "
            f"cycle amplitude {mm(b, 'cycle_amplitude_m')} / {mm(a, 'cycle_amplitude_m')} / {mm(r, 'cycle_amplitude_m')}; "
            f"frequency {_hz(b, 4)} / {_hz(a, 4)} / {_hz(r, 4)} Hz; impacts per cycle {ipc(b)} / {ipc(a)} / {ipc(r)}; "
            f"spectrum off by {b.get('spectrum_distance_decades', float('nan')):.2g} / "
            f"{a.get('spectrum_distance_decades', float('nan')):.2g} decades; distance to the recording (mean "
            f"|ln ratio| of those three) {b['distance_to_recording']:.2g} / {a['distance_to_recording']:.2g}")


def mass_line(em: dict) -> str:
    r, dr = em["ratio_to_sheet"], em["ratio_sigma"]
    off = abs(r - 1) > max(3 * dr, 0.05)
    return (f"effective mass k/omega^2 = {em['effective_mass_kg'] * 1e3:.3g} +- {em['effective_mass_sigma_kg'] * 1e3:.2g} g, "
            f"{r:.3f} +- {dr:.3f} of the sheet's mass (omega fitted on each half)"
            + ("; fitted across the loose mass's impacts, whose momentum loads the primary: not a finding about "
               "the rig (the baseline's free flights give omega without them)" if em.get("across_impacts") else
               "; a finding about the rig: the oscillating mass or the spring is not what the sheet says" if off else
               "; consistent with the sheet"))
