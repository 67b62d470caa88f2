"""A compliant contact seen by the impact law: the rigid reconstruction puts the secondary at the wall at
each pulse's centre, which it reached Tc/2 earlier and leaves Tc/2 later, so its flights lie beyond the
walls there by the approach and separation speeds times Tc/2 (derivation/extensions.py,
contact_wall_overshoot). A larger clearance or a restitution falling with impact speed moves the flights
alike: where the impacts' shape cannot rule out such a contact, an impact-law effect is not named
(verdict.contact_alternative)."""
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import blind_catalogue as bc  # noqa: E402

from impactdamper.generated import extensions as ext  # noqa: E402
from impactdamper.runtime import verdict  # noqa: E402
from impactdamper.runtime.baseline import Group  # noqa: E402
from impactdamper.runtime.impacts import Impacts, secondary_flights  # noqa: E402


def _bouncing(h=0.005, n=5):
    """A secondary bouncing between walls at +-h about a primary at rest, one impact per second."""
    z = np.zeros(n)
    wall = np.where(np.arange(n) % 2 == 0, 1.0, -1.0)
    return Impacts(t=np.arange(n, dtype=float), wall=wall, x=z, v_before=z, dv=z, dv_sigma=z + 1e-3,
                   shape_r=np.zeros(0), shape_block=np.zeros(0, int))


def test_flights_end_and_start_beyond_the_walls_by_the_overshoot():
    imp = _bouncing()
    v0, v1, ok = secondary_flights(imp, 0.005)
    assert np.allclose(v0, -0.01 * imp.wall[:-1]) and np.allclose(v1, v0)  # 2h per second, away from the wall
    into, out = np.full(5, 0.001), np.full(5, 0.0004)
    w0, _, _ = secondary_flights(imp, 0.005, overshoot=(into, out))
    # from h + 0.0004 beyond the right wall to -(h + 0.001) beyond the left: 0.0114 m in a second
    assert np.allclose(w0, -0.0114 * imp.wall[:-1])


def test_the_overshoot_is_half_the_contact_times_each_speed():
    into, out = ext.contact_compliance_contact_wall_overshoot(np.array([0.6, 1.0]), 0.7, 0.004)
    assert np.allclose(into, [0.0012, 0.002]) and np.allclose(out, [0.00084, 0.0014])


def _alternative(Tc, err, drop, named_drop, limit=0.006, group="impact_law", accel=False):
    n = 200
    sig = np.full(n, 1.0)
    r0 = np.random.default_rng(1).standard_normal(n) * np.sqrt(1 + named_drop / n)
    # the named candidate's residuals: chi^2 lower than the baseline's by named_drop
    r1 = r0 * np.sqrt(max(np.sum(r0**2) - named_drop, 0.0) / np.sum(r0**2))
    ctx = SimpleNamespace(groups={"impact_law": Group("impact_law", r0, sig, n, np.arange(n) % 2)},
                          pulses=object() if accel else None)
    best = {"effect": "clearance_asymmetry", "group": group, "_group": Group("impact_law", r1, sig, n, np.arange(n) % 2)}
    contact = {"effect": "contact_compliance", "applicable": True, "detection_limit": {"Tc_s": limit},
               "impact_law_contact": {"Tc_s": Tc, "error_s": err, "chi2_drop": drop}}
    return verdict.contact_alternative(ctx, [best, contact], best)


def test_a_contact_stands_beside_an_impact_law_effect_only_where_the_shape_allows_it():
    """bc5623-like: 2.4 +- 0.13 ms, 5 less chi^2 than the clearance, below a 5.8 ms shape limit: stands.
    Not where its duration is negative (a smaller clearance), within two errors of 0, longer than the
    shape's limit (bc012's drag: 4.6 ms against 2.9 ms), or short of the named effect by more than
    DELTA_BIC; not on an accelerometer (its pulses show a contact) nor beside a law of the free flight."""
    assert _alternative(0.0024, 0.00013, 320.0, 325.0, limit=0.0058) is not None
    assert _alternative(0.0024, 0.00013, 340.0, 325.0, limit=0.0058) is not None
    assert _alternative(-0.0022, 0.00012, 300.0, 400.0) is None
    assert _alternative(0.0002, 0.00015, 300.0, 300.0) is None
    assert _alternative(0.0046, 0.0004, 156.0, 160.0, limit=0.0029) is None
    assert _alternative(0.0024, 0.00013, 300.0, 325.0) is None
    assert _alternative(0.0024, 0.00013, 320.0, 325.0, accel=True) is None
    assert _alternative(0.0024, 0.00013, 320.0, 325.0, group="free_flight") is None


def test_the_impact_law_fits_a_contacts_duration(tmp_path):
    """Blind tune seed 32, a 6.3 ms contact at 0.3 % noise (displacement): the duration the impact law fits
    on the rigid impacts is the simulator's to within 15 %; a clean recording's (seed 2106, 0.1 %) within
    half a millisecond of zero."""
    from impactdamper.runtime.baseline import build_context
    from impactdamper.runtime.candidates import _impact_law_contact
    from impactdamper.runtime.recording import load_recording

    for seed, label in ((32, "contact_compliance"), (2106, "none")):
        (tmp_path / str(seed)).mkdir()
        csv, rig, sheet, truth, t = bc.write_for_test(tmp_path / str(seed), seed)
        assert truth["label"] == label
        ctx = build_context(load_recording(csv, rig))
        fit = _impact_law_contact(ctx, 0.02)
        if label == "none":
            assert abs(fit["Tc_s"]) < 0.0005, fit
        else:
            assert fit["Tc_s"] == pytest.approx(truth["true"]["contact"]["Tc"], rel=0.15), fit
            assert fit["Tc_s"] > 5 * fit["error_s"]


def test_a_contact_the_shape_cannot_see_is_not_named_a_clearance(tmp_path):
    """The spent held-out seed 5623, a 2.9 ms contact at 0.1 % (displacement, every impact seen), its shape
    short of the likelihood-ratio rule: a clearance, a restitution curve and a drag each gained several
    times what they gain on its clean replicates, and the near-miss rule named the clearance (a false
    alarm). The impact law fits a contact about as long as the simulator's, shorter than the shape could
    show, explaining the impact law as well as the clearance: `unexplained`, both named as the two it
    cannot tell apart."""
    from impactdamper.runtime.diagnose import diagnose
    from impactdamper.runtime.recording import load_recording

    csv, rig, sheet, truth, t = bc.write_for_test(tmp_path, 5623)
    assert truth["label"] == "contact_compliance"
    d = diagnose(load_recording(csv, rig))
    v = d["verdict"]
    assert v["effect"] == "unexplained", v["explanation"]
    assert "contact_compliance" in v["ambiguous"] and "clearance_asymmetry" in v["ambiguous"]
    fit = next(c for c in d["candidates"] if c["effect"] == "contact_compliance")["impact_law_contact"]
    assert fit["Tc_s"] == pytest.approx(truth["true"]["contact"]["Tc"], rel=0.3)
