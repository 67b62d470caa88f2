"""Where the impacts are seen, and where they are not: the gates of runtime/verdict.py that ask how many of
the baseline's simulated impacts are above the noise and found (impacts_mostly_seen, impacts_mostly_visible,
MIN_FOUND, impacts_lost) and what passes them (SEEN_STRONG_GAIN, a contact's shape, a confirmed stick-slip)."""
import json
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from impactdamper.runtime import verdict

sys.path.insert(0, str(Path(__file__).parent))
import blind_catalogue as bc  # noqa: E402


def _ctx(displacement=True, damper=True, vis=None, lower_bound=False, flight_misfit=None):
    rig = SimpleNamespace(has_damper=damper)
    rec = SimpleNamespace(displacement=[0.0] if displacement else None, rig=rig)
    groups = {} if flight_misfit is None else {"free_flight": SimpleNamespace(misfit=flight_misfit)}
    return SimpleNamespace(rec=rec, noise=SimpleNamespace(lower_bound=lower_bound), visibility=vis, groups=groups)


def _diagnose_seed(tmp_path, seed):
    """diagnose's JSON output on blind seed `seed`'s recording, and its truth."""
    from impactdamper.cli.main import main

    csv, rig, sheet, truth, t = bc.write_for_test(tmp_path, seed)
    out = tmp_path / "d.json"
    assert main(["diagnose", str(csv), "--rig", str(rig), f"--json={out}"]) == 0
    return json.loads(out.read_text()), truth


@pytest.mark.parametrize("seed", [2076, 2028])
def test_a_guides_drag_is_named_by_its_gain_where_every_impact_is_seen(tmp_path, seed):
    """Blind tune seeds 2076 (displacement) and 2028 (accelerometer), 0.1 %, the simulator's drag of the
    loose mass on its guide: every impact seen, the impact law misfits less than the clean recordings'
    limit (1.33 and 0.77 x noise), but the drag takes off more of it, fitted and held out, than any clean
    recording's impact-law candidate does (SEEN_STRONG_GAIN); named beside its rivals (a clearance, a
    restitution law) fitted with it."""
    d, truth = _diagnose_seed(tmp_path, seed)
    assert truth["label"] == "secondary_friction"
    il = d["baseline"]["groups"]["impact_law"]["misfit"]
    assert il < verdict.MISFIT_BY_SENSOR[truth["sensor"]]["impact_law"]
    drag = next(c for c in d["candidates"] if c["effect"] == "secondary_friction")
    assert min(drag["gain"], drag["cv_gain"]) > verdict.SEEN_STRONG_GAIN > verdict.MIN_GAIN
    assert d["verdict"]["effect"] == "secondary_friction", d["verdict"]["explanation"]


def test_mostly_seen_needs_most_impacts_above_the_noise_and_found():
    """verdict.impacts_mostly_seen: at least MOSTLY_SEEN of the simulated impacts visible and that share of
    those found; a damper rig only (without impacts the flights cross none, but no law is kept from its
    misfit limit either: the track's friction profile gains on clean recordings), never with a noise
    level that is only a lower bound."""
    m = verdict.MOSTLY_SEEN
    ok = {"impacts": 300, "visible": int(0.85 * 300), "visible_fraction": 0.85, "detected": int(0.85 * 0.85 * 300) + 1}
    assert verdict.impacts_mostly_seen(_ctx(vis=ok))
    assert verdict.impacts_mostly_seen(_ctx(displacement=False, vis=ok))
    assert not verdict.impacts_mostly_seen(_ctx(vis=dict(ok, visible_fraction=m - 0.01)))
    # fewer above the noise, but carrying nearly all the momentum: the rest change a flight little
    few = dict(ok, visible_fraction=m - 0.05, visible_momentum_fraction=verdict.SEEN_MOMENTUM + 0.005)
    assert verdict.impacts_mostly_seen(_ctx(vis=few))
    assert not verdict.impacts_mostly_seen(_ctx(vis=dict(few, visible_momentum_fraction=verdict.SEEN_MOMENTUM - 0.01)))
    assert not verdict.impacts_mostly_seen(_ctx(vis=dict(few, detected=int(m * ok["visible"]) - 1)))
    assert not verdict.impacts_mostly_seen(_ctx(vis=dict(ok, detected=int(m * ok["visible"]) - 1)))
    assert not verdict.impacts_mostly_seen(_ctx(vis=ok, lower_bound=True))
    assert not verdict.impacts_mostly_seen(_ctx(damper=False))
    assert not verdict.impacts_mostly_seen(_ctx(vis=None))
    # every impact seen is mostly seen
    full = {"impacts": 300, "visible": 297, "visible_fraction": 0.99, "detected": 296}
    assert verdict.impacts_mostly_seen(_ctx(vis=full))
    # fewer found than the baseline simulates, but free flights between them as close to the noise as clean
    # recordings' (no flight across a missed impact): the recording has fewer impacts
    thin = dict(full, detected=int(0.58 * 297))
    assert not verdict.impacts_mostly_seen(_ctx(vis=thin))
    assert verdict.impacts_mostly_seen(_ctx(vis=thin, flight_misfit=verdict.SEEN_FLIGHT_MISFIT - 0.01))
    assert not verdict.impacts_mostly_seen(_ctx(vis=thin, flight_misfit=verdict.SEEN_FLIGHT_MISFIT + 0.01))
    assert not verdict.impacts_mostly_seen(_ctx(vis=dict(thin, visible_fraction=m - 0.01), flight_misfit=1.0))
    assert not verdict.impacts_mostly_seen(_ctx(vis=thin, flight_misfit=1.0, lower_bound=True))


def test_a_drag_that_thins_the_impacts_is_named_though_fewer_are_found_than_simulated(tmp_path):
    """Spent held-out seed 6565 (0.1 % AR(1) noise, displacement, second rig; a guide's drag): the drag slows
    the loose mass and the recording has 172 impacts where the baseline's simulation has about 296; every one of
    the simulator's is found and the free flights between them misfit 1.2 x noise. Counted against the
    simulation the impacts were not "mostly seen", and the drag, gaining 16 % (13 % held out) against nothing
    on the null model's replicates, stayed `none`."""
    d, truth = _diagnose_seed(tmp_path, 6565)
    assert truth["label"] == "secondary_friction"
    vis = d["baseline"]["impact_visibility"]
    assert vis["detected"] < verdict.MOSTLY_SEEN * vis["visible"]  # the premise: fewer than simulated
    assert d["verdict"]["effect"] == "secondary_friction", d["verdict"]


@pytest.mark.parametrize("seed", [2100, 2102])
def test_a_spring_law_is_named_below_the_misfit_limit_where_impacts_are_mostly_seen(tmp_path, seed):
    """Blind tune seeds 2100 (displacement, 0.1 % noise) and 2102 (accelerometer, 0.3 %), each a spring law
    of another form than the candidate's: nearly every impact seen and found, the free flights misfit less
    than the clean recordings' limit, yet the spring candidate takes more off them, fitted and held out,
    than MIN_GAIN (no clean tune recording with its impacts mostly seen gains 2 %): named. (Seed 2102 since
    93be7f2: the null model's closest simulation is the fitted damper's, 77 % of its impacts above the
    noise, carrying 99.9 % of their momentum: mostly seen by SEEN_MOMENTUM, a strict xfail before it.)"""
    d, truth = _diagnose_seed(tmp_path, seed)
    assert truth["label"] == "spring_nonlinearity"
    ff = d["baseline"]["groups"]["free_flight"]["misfit"]
    assert ff < verdict.MISFIT_BY_SENSOR[truth["sensor"]]["free_flight"]
    v = d["baseline"]["impact_visibility"]
    above = v["visible_fraction"] >= verdict.MOSTLY_SEEN or v["visible_momentum_fraction"] >= verdict.SEEN_MOMENTUM
    assert above and v["detected"] >= verdict.MOSTLY_SEEN * v["visible"]
    spring = next(c for c in d["candidates"] if c["effect"] == "spring_nonlinearity")
    assert min(spring["gain"], spring["cv_gain"]) > verdict.MIN_GAIN
    assert d["verdict"]["effect"] == "spring_nonlinearity", d["verdict"]["explanation"]


def _flight_candidate(vis, cv_gain, misfit=1.5, gain=0.3, n=400, group="free_flight", effect="spring_nonlinearity",
                      **rig):
    """score_candidate on a group (the free flights unless told) misfitting `misfit` x noise (below the
    clean recordings' limit), a candidate taking `gain` of its RMS off (fitted) and `cv_gain` held out."""
    from impactdamper.runtime.baseline import Group

    rng = np.random.default_rng(5)
    z = rng.standard_normal(n)
    z *= misfit / np.sqrt(np.mean(z**2))
    sig = np.full(n, 1e-4)
    g0 = Group(group, z * sig, sig, n / 4, np.arange(n) % 2)
    g1 = Group(group, (1 - gain) * z * sig, sig, n / 4, np.arange(n) % 2)
    ctx = _ctx(vis=vis, **rig)
    ctx.groups = {group: g0}
    res = dict(group=g1, k=3, cv_gain=cv_gain, params={"c": 0.1}, errors={"c": 0.01})
    return verdict.score_candidate(ctx, effect, res)


def test_below_the_misfit_limit_an_impact_law_is_named_by_its_gain_where_impacts_are_mostly_seen():
    """An impact law misfitting 1.5 x noise (below the displacement limit), a curve taking 40 % of it off
    and 45 % held out: named where most impacts are seen, though not all (SEEN_STRONG_GAIN); not where many
    hide, nor when either gain stays under SEEN_STRONG_GAIN."""
    assert 1.5 < verdict.MISFIT_BY_SENSOR["displacement"]["impact_law"]
    mostly = {"impacts": 300, "visible": 270, "visible_fraction": 0.9, "detected": 260}
    assert verdict.MOSTLY_SEEN <= 0.9
    hidden = dict(mostly, visible_fraction=0.6, visible=180, detected=170)

    def law(vis, gain=0.4, cv_gain=0.45):
        return _flight_candidate(vis, cv_gain, gain=gain, group="impact_law", effect="restitution_velocity")

    assert law(mostly)["accepted"]
    assert not law(hidden)["accepted"]
    assert not law(mostly, cv_gain=0.25)["accepted"] and not law(mostly, gain=0.25)["accepted"]


def test_below_the_misfit_limit_a_flight_law_is_named_only_where_impacts_are_mostly_seen_and_it_holds_out():
    """A misfit of 1.5 x noise (below the displacement limit) and 30 % of it taken off: accepted where the
    impacts are mostly seen and the held-out gain keeps at least SEEN_FLIGHT_CV_SHARE of the fitted one;
    not where many impacts hide, nor when it holds out far worse than it fits (an ill-posed refit)."""
    assert 1.5 < verdict.MISFIT_BY_SENSOR["displacement"]["free_flight"]
    seen = {"impacts": 300, "visible": 270, "visible_fraction": 0.9, "detected": 260}
    hidden = dict(seen, visible_fraction=0.6, visible=180, detected=170)
    assert _flight_candidate(seen, cv_gain=0.28)["accepted"]
    assert not _flight_candidate(hidden, cv_gain=0.28)["accepted"]
    assert not _flight_candidate(seen, cv_gain=0.12)["accepted"]  # 0.12 < 0.5 x 0.3
    # above the limit the misfit rule names it as before, where impacts hide too
    assert _flight_candidate(hidden, cv_gain=0.2, misfit=3.0, gain=0.5)["accepted"]


def test_without_a_damper_a_displacements_flight_law_is_named_below_the_misfit_limit():
    """No impact can cut a rig's free flight without a damper: on a displacement recording a flight law is
    named by the gain rules there as where impacts are mostly seen (verdict.flights_whole); not on an
    accelerometer's (whose clean recordings without a damper gain 12-30 % with a spring law), nor with a
    noise level that is only a lower bound."""
    assert _flight_candidate(None, cv_gain=0.28, damper=False)["accepted"]
    assert not _flight_candidate(None, cv_gain=0.12, damper=False)["accepted"]  # holds out too little
    assert not _flight_candidate(None, cv_gain=0.28, damper=False, displacement=False)["accepted"]
    assert not _flight_candidate(None, cv_gain=0.28, damper=False, lower_bound=True)["accepted"]
    assert not _flight_candidate(None, cv_gain=0.28)["accepted"]  # a damper whose impacts nobody simulated


@pytest.mark.parametrize("seed", [5505, 2034])
def test_without_a_damper_a_weak_spring_is_named_and_a_clean_recording_is_not(tmp_path, seed):
    """Blind seeds without a damper, displacement, 0.3 % and 0.1 % noise: 5505 (the spent held-out half
    5419-5543) a spring law of the simulator's form, its free flights misfitting less than the clean
    recordings' limit; 2034 (a tune half) clean. The spring is named, the clean recording is not."""
    d, truth = _diagnose_seed(tmp_path, seed)
    assert not truth["true"]["m"] and truth["sensor"] == "displacement"
    assert d["baseline"]["groups"]["free_flight"]["misfit"] < verdict.MISFIT_BY_SENSOR["displacement"]["free_flight"]
    assert d["verdict"]["effect"] == truth["label"], d["verdict"]["explanation"]


def test_a_contacts_shape_needs_its_impacts_above_the_noise_not_found():
    """impacts_mostly_visible: MOSTLY_SEEN of the simulated impacts above the noise, however few of them
    the detector found (a long contact rounds the kinks it looks for: the spent held-out bc4567, 71 %
    found); still a damper rig, and not with a noise level that is only a lower bound."""
    m = verdict.MOSTLY_SEEN
    few_found = {"impacts": 300, "visible": 297, "visible_fraction": 0.99, "detected": 150}
    assert verdict.impacts_mostly_visible(_ctx(vis=few_found))
    assert not verdict.impacts_mostly_seen(_ctx(vis=few_found))
    assert not verdict.impacts_mostly_visible(_ctx(vis=dict(few_found, visible_fraction=m - 0.01)))
    assert not verdict.impacts_mostly_visible(_ctx(vis=few_found, lower_bound=True))
    assert not verdict.impacts_mostly_visible(_ctx(vis=few_found, damper=False))
    assert not verdict.impacts_mostly_visible(_ctx(vis=None))


def _contact(vis, lr_cv):
    """score_candidate on a contact whose RMS gain is nothing (the shape group is mostly noise) but whose
    held-out likelihood ratios are lr_cv."""
    from impactdamper.runtime.baseline import Group

    n = 400
    z = np.random.default_rng(7).standard_normal(n)
    sig = np.full(n, 1e-4)
    g = Group("impact_shape", z * sig, sig, n / 4, np.arange(n) % 2)
    ctx = _ctx(vis=vis)
    ctx.groups = {"impact_shape": g}
    ctx.coef = {"omega": 37.0}
    res = dict(group=g, k=1, cv_gain=0.0, params={"Tc_s": 0.005}, errors={"Tc_s": 0.0003},
               shape_lr=2 * min(lr_cv), shape_lr_cv=lr_cv, shape_limit=lambda level: 0.002)
    return verdict.score_candidate(ctx, "contact_compliance", res)


def test_a_contact_is_named_by_its_shape_where_its_impacts_are_visible_though_few_were_found():
    """Every impact above the noise, half of them found, held-out likelihood ratios 105 and 96 (bc4567's):
    named by its shape; not where most impacts are below the noise, nor with one ratio under CONTACT_LR_EACH
    or the two summing to less than 2 x CONTACT_LR; named with one under CONTACT_LR where the other makes
    up for it (the spent held-out bc5751's 22.6 and 8.3)."""
    found_half = {"impacts": 300, "visible": 297, "visible_fraction": 0.99, "detected": 150}
    hidden = dict(found_half, visible_fraction=0.5, visible=150)
    c = _contact(found_half, [105.0, 96.0])
    assert c["accepted"] and c["shape_likelihood_ratio"]["named_by_it"]
    assert c["detection_limit"]["Tc_s"] == pytest.approx(0.002)
    assert not _contact(hidden, [105.0, 96.0])["accepted"]
    assert not _contact(found_half, [105.0, verdict.CONTACT_LR_EACH - 0.1])["accepted"]
    assert not _contact(found_half, [verdict.CONTACT_LR + 0.5, verdict.CONTACT_LR - 0.6])["accepted"]
    assert _contact(found_half, [22.6, 8.3])["accepted"]


def test_a_long_contact_whose_halves_differ_is_named_by_its_shape(tmp_path):
    """The spent held-out bc5751: a Hertzian contact of 6.7 ms at the median impact speed, 0.3 % noise, the
    paper's rig. Its two halves of impacts give held-out likelihood ratios on either side of CONTACT_LR;
    together they pass shape_names_contact, and the duration fitted from the shape is the simulator's."""
    d, truth = _diagnose_seed(tmp_path, 5751)
    assert truth["label"] == "contact_compliance"
    c = next(c for c in d["candidates"] if c["effect"] == "contact_compliance")
    lr = c["shape_likelihood_ratio"]["held_out"]
    assert min(lr) < verdict.CONTACT_LR < max(lr) and c["shape_likelihood_ratio"]["named_by_it"]
    assert d["verdict"]["effect"] == "contact_compliance", d["verdict"]["explanation"]
    assert c["params"]["Tc_s"] == pytest.approx(truth["true"]["contact"]["Tc"], rel=0.25)


def _stick(ratio, accepted=True, strong=False):
    """An accepted stick_slip candidate, its belt speed fitted at `ratio` x the sheet's 0.62 m/s."""
    return {"effect": "stick_slip", "applicable": True, "accepted": accepted, "strong": strong,
            "group": "free_flight", "delta_bic": 2800.0, "rms_before": 2.9e-3, "rms_after": 1.1e-3,
            "misfit_after": 1.6, "cv_gain": 0.58, "explained": 0.9,
            "params": {"belt_speed_m_per_s": 0.62 * ratio, "stick_fraction": 0.14, "stick_phases": 82.0,
                       "belt_speed_sheet_m_per_s": 0.62},
            "errors": {"belt_speed_m_per_s": 0.0004}}


def _decide(cand, vis, misfit=2.0, lower_bound=False):
    """verdict.decide on a displacement recording whose free flights misfit `misfit` x noise (below the
    clean recordings' limit, so a candidate set aside leaves `none`), with this one candidate."""
    ctx = _ctx(vis=vis, lower_bound=lower_bound)
    ctx.groups = {"free_flight": SimpleNamespace(name="free_flight", misfit=misfit, rms=2.9e-3)}
    ctx.impulse_width, ctx.il, ctx.noise.sigma = None, None, 1e-5
    return verdict.decide(ctx, [cand], {"summary": "phase -45..0 deg"})[0]


def test_a_stick_slip_at_the_sheets_belt_speed_passes_the_gates_for_unseen_impacts():
    """The spent held-out bc4633 (a stick-slip at 0.1 %): 148 impacts found of about 295 visible, where
    the baseline, which never sticks, impacts more; its stick fit holds 0.9992 x the sheet's belt speed:
    named past MIN_FOUND, and past the gates for impacts lost in the noise and for a noise level that is
    only a lower bound (not strong there). A stick fit at 0.45 x the sheet's (a clean recording's, tune
    bc2016) or at 1.063 x (the measured sliding run k168Nm_v4300's) is set aside by them, as any free-flight
    law."""
    assert verdict.sticking_confirmed(_stick(0.9992)) and verdict.sticking_confirmed(_stick(1.03))
    assert not verdict.sticking_confirmed(_stick(0.45)) and not verdict.sticking_confirmed(_stick(1.063))
    assert not verdict.sticking_confirmed(dict(_stick(1.0), effect="spring_nonlinearity"))
    missed = {"impacts": 300, "visible": 295, "visible_fraction": 0.98, "visible_momentum_fraction": 0.99,
              "detected": 148}
    lost = dict(missed, visible=3, visible_fraction=0.01, visible_momentum_fraction=0.02, median_z=0.4,
                model="baseline")
    for vis, lb in ((missed, False), (lost, False), (missed, True)):
        v = _decide(_stick(0.9992), vis, lower_bound=lb)
        assert v["effect"] == "stick_slip", v["explanation"]
        assert "rig sheet's belt speed" in v["explanation"]
        for off in (0.45, 1.063):  # a clean recording's, a sliding run's (k168Nm_v4300)
            assert _decide(_stick(off), vis, lower_bound=lb)["effect"] == "none"
    # a fit not accepted by the rules before the gates stays unnamed
    assert _decide(_stick(1.0, accepted=False), missed)["effect"] == "none"


def _stick_scored(ratio, gain=0.11, cv_gain=0.07, misfit=2.56, damper=True, err=0.001):
    """score_candidate on a stick fit taking `gain` of a free-flight misfit of `misfit` x noise off (far less
    than MIN_EXPLAINED of its excess), its belt speed fitted at `ratio` x the sheet's 0.46 m/s +- `err`."""
    from impactdamper.runtime.baseline import Group

    n = 400
    z = np.random.default_rng(3).standard_normal(n)
    z *= misfit / np.sqrt(np.mean(z**2))
    sig = np.full(n, 1e-4)
    g0 = Group("free_flight", z * sig, sig, n, np.arange(n) % 2)
    g1 = Group("free_flight", (1 - gain) * z * sig, sig, n, np.arange(n) % 2)
    ctx = _ctx(vis=None, damper=damper)
    ctx.groups = {"free_flight": g0}
    res = dict(group=g1, k=3, cv_gain=cv_gain, limit_from_errors=False,
               params={"belt_speed_m_per_s": 0.46 * ratio, "belt_speed_sheet_m_per_s": 0.46, "stick_fraction": 0.1},
               errors={"belt_speed_m_per_s": err})
    return verdict.score_candidate(ctx, "stick_slip", res)


def test_a_stick_fit_at_the_sheets_belt_speed_is_named_by_the_belt_speed_alone():
    """Tune bc2066's stick fit (11 % gained, 7 % held out, its belt speed 0.994 x the sheet's) explains less
    than MIN_EXPLAINED of the excess misfit: accepted all the same, the belt speed being the evidence, with
    a damper or without (tune bc100), and so are fits that gain less than MIN_GAIN or nothing at all (tune
    bc2116 at 1 % noise: 4 % gained, Delta BIC 3; bc052: 0.992 x the sheet +- 0.8 %, 8.6 % worse than the
    baseline); not at 0.45 x the sheet's (a clean recording's fit), nor at the measured sliding runs'
    0.906-1.135 x (k1002Nm_v4300, k168Nm_v1100; their stick fits gain 22-55 %), nor with a belt speed whose
    standard error is wider than half the agreement's window (2.6 % of the sheet's: a loose fit landing near
    the sheet)."""
    c = _stick_scored(0.994)
    assert c["explained"] < verdict.MIN_EXPLAINED and c["accepted"]
    assert _stick_scored(0.994, damper=False)["accepted"]
    assert _stick_scored(0.989, gain=0.04, cv_gain=0.04)["accepted"]
    assert _stick_scored(0.992, gain=-0.086, cv_gain=-0.086)["accepted"]
    for sliding in (0.906, 1.063, 1.135):
        assert not _stick_scored(sliding, gain=0.31, cv_gain=0.21, damper=False)["accepted"]
    assert not _stick_scored(0.45)["accepted"]
    assert not _stick_scored(0.994, err=0.012)["accepted"]
    assert _stick_scored(0.994, err=0.009)["accepted"]


def test_sticking_confirmed_comes_before_a_larger_delta_bic():
    """The spent held-out bc5515 (an accelerometer's stick-slip at 0.1 %): its stick fit holds 0.9994 x the
    sheet's belt speed but gains nothing (Delta BIC -10), the impact law misfitting across the stick phases;
    with another candidate accepted at a larger Delta BIC, the stuck phases still decide, and the
    explanation says the stick model itself fits no better."""
    stick = dict(_stick(0.9994), delta_bic=-10.3, cv_gain=0.0, rms_after=2.9e-3, misfit_after=2.0)
    other = {"effect": "clearance_asymmetry", "applicable": True, "accepted": True, "strong": False,
             "group": "impact_law", "delta_bic": 500.0, "rms_before": 1e-3, "rms_after": 5e-4, "misfit_after": 1.0,
             "cv_gain": 0.3, "explained": 0.8, "params": {"clearance_over_sheet": 1.1}, "errors": {}}
    ctx = _ctx(vis=None)
    ctx.groups = {"free_flight": SimpleNamespace(name="free_flight", misfit=2.0, rms=2.9e-3),
                  "impact_law": SimpleNamespace(name="impact_law", misfit=3.0, rms=1e-3)}
    ctx.impulse_width, ctx.il, ctx.noise.sigma = None, None, 1e-5
    v = verdict.decide(ctx, [other, stick], {"summary": "phase -45..0 deg"})[0]
    assert v["effect"] == "stick_slip", v["explanation"]
    assert "does not fit the free flights better" in v["explanation"]
    assert "rig sheet's belt speed" in v["explanation"]


def test_the_output_says_why_impacts_count_as_mostly_seen():
    """verdict.mostly_seen_by, which diagnose writes as baseline.impacts_mostly_seen: the reason the gate holds."""
    full = {"impacts": 300, "visible": 297, "visible_fraction": 0.99, "detected": 296}
    thin = dict(full, detected=int(0.58 * 297))
    assert verdict.mostly_seen_by(_ctx(vis=full)) == "found"
    assert verdict.mostly_seen_by(_ctx(vis=thin, flight_misfit=1.0)) == "free flights' misfit"
    assert verdict.mostly_seen_by(_ctx(vis=thin, flight_misfit=2.0)) is None
