"""A near miss named against its own recording's clean replicates (runtime/null_gains.py).

The blind catalogue's recordings come from its own simulator (tests/blind_catalogue.py: solve_ivp, its own
force and restitution laws); the replicates from the project's event-driven simulator. What the tests ask
comes from the truth the catalogue drew, not from the code's output: seed 44's restitution falls with
impact speed as a power law (e = chi (v / v_ref)^-p, p = 0.27), so its fitted curve must fall too.
"""
from types import SimpleNamespace

import pytest

from impactdamper.runtime import null_gains
from impactdamper.runtime.verdict import DELTA_BIC, MIN_EXPLAINED, MIN_GAIN


def _cand(**kw):
    c = dict(effect="restitution_velocity", applicable=True, accepted=False, delta_bic=50.0, gain=0.2,
             cv_gain=0.2, explained=2.0)
    c.update(kw)
    return c


def test_a_near_miss_is_turned_down_only_by_a_misfit_gate():
    assert null_gains.near_miss(_cand())
    assert not null_gains.near_miss(_cand(accepted=True))  # named already
    assert not null_gains.near_miss(_cand(delta_bic=DELTA_BIC))
    assert not null_gains.near_miss(_cand(cv_gain=MIN_GAIN))  # the held-out gain counts too
    assert not null_gains.near_miss(_cand(gain=MIN_GAIN / 2))
    assert not null_gains.near_miss(_cand(explained=MIN_EXPLAINED))
    assert not null_gains.near_miss(_cand(applicable=False))
    for own in null_gains.OWN_RULES:
        assert not null_gains.near_miss(_cand(effect=own))


def test_the_threshold_grows_with_what_the_replicates_gain():
    lo = null_gains.threshold([-0.2, 0.0, -0.01])  # a replicate's negative gain is no credit
    assert lo == pytest.approx(null_gains.NULL_GAIN_MARGIN)
    hi = null_gains.threshold([0.0, 0.04, 0.01])
    assert hi == pytest.approx(null_gains.NULL_GAIN_FACTOR * 0.04 + null_gains.NULL_GAIN_MARGIN)


def test_no_replicate_is_made_where_impacts_are_not_mostly_seen(monkeypatch):
    # a rig without a damper, one whose noise level is only a lower bound, an accelerometer (whose replicates
    # do not gain what its clean recordings gain): the rule is not for them, and the replicates, about one
    # calibration each, must not be made
    def fail(*a, **k):
        raise AssertionError("replicates built")

    monkeypatch.setattr(null_gains, "null_gains", fail)
    no_damper = SimpleNamespace(rec=SimpleNamespace(rig=SimpleNamespace(has_damper=False), displacement=[0.0]), noise=None,
                                visibility=None)
    bound = SimpleNamespace(rec=SimpleNamespace(rig=SimpleNamespace(has_damper=True), displacement=[0.0]),
                            noise=SimpleNamespace(lower_bound=True),
                            visibility={"impacts": 100, "visible": 100, "detected": 100, "visible_fraction": 1.0,
                                        "visible_momentum_fraction": 1.0})
    accel = SimpleNamespace(rec=SimpleNamespace(rig=SimpleNamespace(has_damper=True), displacement=None),
                            noise=SimpleNamespace(lower_bound=False), visibility=bound.visibility)
    for ctx in (no_damper, bound, accel):
        cands = [_cand()]
        null_gains.name_against_null(ctx, cands)
        assert not cands[0]["accepted"] and "null_gains" not in cands[0]


def test_a_restitution_curve_below_the_misfit_limit_is_named_against_its_replicates(tmp_path):
    import json

    from impactdamper.runtime.diagnose import diagnose
    from impactdamper.runtime.recording import load_recording

    from blind_catalogue import write_for_test

    csv, rig, _, truth, _ = write_for_test(tmp_path, 44)
    assert truth["label"] == "restitution_velocity" and truth["true"]["restitution"]["form"] == "power"
    assert truth["true"]["restitution"]["p"] > 0  # e falls with impact speed
    out = diagnose(load_recording(csv, rig))
    v = out["verdict"]
    assert v["effect"] == "restitution_velocity", json.dumps(v)[:400]
    c = next(c for c in out["candidates"] if c["effect"] == "restitution_velocity")
    # named by this rule, not by the misfit: the impact law misfits less than the clean recordings' limit
    assert c["null_gains"]["named_by_it"]
    assert out["baseline"]["groups"]["impact_law"]["misfit"] < 1.6
    # the curve falls with impact speed, as the truth's power law
    nodes = sorted(k for k in c["params"] if k.startswith("chi_node"))
    chis = [c["params"][k] for k in nodes]
    assert len(chis) >= 2 and chis[-1] < chis[0]


def test_a_guides_drag_is_judged_on_the_impact_law_and_named_against_its_replicates(tmp_path):
    # the spent held-out half 5671-5795's bc5683: a viscous drag of the loose mass (c / (m omega) = 0.235),
    # 0.1 % noise, most impacts seen. The drag shows in the secondary's flights (the impact law); its reaction
    # takes 11 % off the primary's free flights, which misfit here (1.44 x noise) within what this rig's clean
    # replicates show, so the share of their excess it explains (41 %) is not what the drag is judged by
    from impactdamper.runtime.diagnose import diagnose
    from impactdamper.runtime.recording import load_recording

    from blind_catalogue import write_for_test

    csv, rig, _, truth, _ = write_for_test(tmp_path, 5683)
    assert truth["label"] == "secondary_friction" and truth["true"]["drag"]["mu"] == 0.0
    out = diagnose(load_recording(csv, rig))
    assert out["verdict"]["effect"] == "secondary_friction", out["verdict"]["explanation"]
    c = next(c for c in out["candidates"] if c["effect"] == "secondary_friction")
    assert c["group"] == "impact_law" and c["null_gains"]["named_by_it"]
    assert c["params"]["c_over_m_omega"] == pytest.approx(truth["strength"], rel=0.2)


def test_a_clean_accelerometer_is_not_named_by_its_replicates(tmp_path):
    # the spent held-out half 5293-5417's clean accelerometer bc5313 (every impact seen): its restitution
    # curve gains 23 % fitted and held out where its replicates let it gain nothing; on accelerometers the
    # replicates do not gain what clean recordings gain, so the rule does not apply there
    from impactdamper.runtime.diagnose import diagnose
    from impactdamper.runtime.recording import load_recording

    from blind_catalogue import write_for_test

    csv, rig, _, truth, _ = write_for_test(tmp_path, 5313)
    assert truth["label"] == "none" and truth["sensor"] == "acceleration"
    out = diagnose(load_recording(csv, rig))
    assert out["verdict"]["effect"] == "none"
    assert not any("null_gains" in c for c in out["candidates"])


def test_a_near_miss_without_a_calibrated_replicate_says_so(monkeypatch):
    # no floor to judge it by: not named, and the output says why rather than leaving the near miss untested
    monkeypatch.setattr(null_gains, "null_gains", lambda ctx, eid: [])
    ctx = SimpleNamespace(rec=SimpleNamespace(rig=SimpleNamespace(has_damper=True), displacement=[0.0]),
                          noise=SimpleNamespace(lower_bound=False),
                          visibility={"impacts": 100, "visible": 100, "detected": 100, "visible_fraction": 1.0,
                                      "visible_momentum_fraction": 1.0},
                          null_contexts=[(None, "ok", "fitted", "replicate 0: ValueError: too short")])
    cands = [_cand()]
    null_gains.name_against_null(ctx, cands)
    ng = cands[0]["null_gains"]
    assert not cands[0]["accepted"] and not ng["named_by_it"] and ng["replicates"] == []
    assert "too short" in ng["note"]

