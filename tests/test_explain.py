"""The verdict's wording says where each number comes from: a fitted ratio to a sheet value is fitted, a
value read from the rig sheet is labelled so."""
from impactdamper.runtime.candidates import explain


def test_a_fitted_ratio_to_the_sheet_is_not_called_a_sheet_value():
    text = explain("clearance_asymmetry", {"clearance_m": 0.0298, "clearance_over_sheet": 1.142},
                   {"clearance_m": 1e-4, "clearance_over_sheet": 0.004})
    assert "from the rig sheet" not in text
    assert "Fitted: clearance_m = 0.0298 +- 0.0001, clearance_over_sheet = 1.142 +- 0.004." in text


def test_a_value_read_from_the_sheet_is_labelled_so():
    text = explain("stick_slip", {"belt_speed_m_per_s": 4.6e-5, "belt_speed_sheet_m_per_s": 4.2e-5},
                   {"belt_speed_m_per_s": 2e-7})
    assert "Fitted: belt_speed_m_per_s = 4.6e-05 +- 2e-07; from the rig sheet: belt_speed_sheet_m_per_s = 4.2e-05" in text


def test_stick_slip_states_no_detection_limit():
    """The stick-slip candidate's evidence is its stick phases, not the size of a parameter: no 'nothing
    larger than' from the errors of its belt speed."""
    from types import SimpleNamespace

    import numpy as np

    from impactdamper.runtime.baseline import Group
    from impactdamper.runtime.verdict import score_candidate

    rng = np.random.default_rng(0)
    n = 400
    block = np.arange(n) % 2
    g0 = Group("free_flight", 3.0 * rng.standard_normal(n), np.ones(n), float(n), block)
    g1 = Group("free_flight", rng.standard_normal(n), np.ones(n), float(n), block)
    ctx = SimpleNamespace(groups={"free_flight": g0}, noise=None, visibility=None,
                          rec=SimpleNamespace(displacement=np.zeros(1), rig=SimpleNamespace(has_damper=False)))
    res = dict(group=g1, k=2, params={"belt_speed_m_per_s": 4.6e-5, "s_static": 0.0145},
               errors={"belt_speed_m_per_s": 2e-7, "s_static": 0.3}, cv_gain=0.5,
               limit_from_errors=False)  # as stick_slip.candidate returns it
    c = score_candidate(ctx, "stick_slip", res)
    assert c["accepted"] and c["detection_limit"] == {}
    other = score_candidate(ctx, "friction_higher_order", dict(res, params={"c4": 0.1}, errors={"c4": 0.01},
                                                               limit_from_errors=True))
    assert other["detection_limit"]["c4"] > 0  # the others still state one
