"""Where every impact is seen, a law of the free flights needs only the noise's limit (verdict.naming_limits)."""
import json
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

from impactdamper.runtime import verdict

sys.path.insert(0, str(Path(__file__).parent))
import blind_catalogue as bc  # noqa: E402


def _ctx(displacement=True, damper=True, vis=None, lower_bound=False):
    rig = SimpleNamespace(has_damper=damper)
    rec = SimpleNamespace(displacement=[0.0] if displacement else None, rig=rig)
    return SimpleNamespace(rec=rec, noise=SimpleNamespace(lower_bound=lower_bound), visibility=vis)


def test_the_relaxed_limit_applies_only_where_no_impact_can_hide():
    full = {"impacts": 300, "visible": 297, "visible_fraction": 0.99, "detected": 296}
    seen = verdict.naming_limits(_ctx(vis=full))
    assert seen["free_flight"] == verdict.FREE_FLIGHT_ALL_SEEN
    # the other groups and `unexplained`'s limits are the clean recordings' as before
    assert seen["impact_law"] == verdict.misfit_limits(_ctx(vis=full))["impact_law"]
    assert verdict.misfit_limits(_ctx(vis=full))["free_flight"] > verdict.FREE_FLIGHT_ALL_SEEN
    assert verdict.naming_limits(_ctx(damper=False))["free_flight"] == verdict.FREE_FLIGHT_ALL_SEEN
    hidden = [dict(full, visible_fraction=0.9),  # a tenth of the impacts below the noise
              dict(full, detected=250),  # fewer found than the noise lets a detector see
              None]  # no simulation to say
    for v in hidden:
        assert verdict.naming_limits(_ctx(vis=v))["free_flight"] == verdict.misfit_limits(_ctx())["free_flight"]
    # an accelerometer keeps its own limits; a noise level that is only a lower bound overstates visibility
    assert verdict.naming_limits(_ctx(displacement=False, vis=full)) == verdict.misfit_limits(_ctx(displacement=False))
    assert verdict.naming_limits(_ctx(vis=full, lower_bound=True))["free_flight"] == \
        verdict.misfit_limits(_ctx())["free_flight"]


def test_a_spring_below_the_clean_limit_is_named_where_every_impact_is_seen(tmp_path):
    """Blind tune seed 84 (displacement, 0.1 %, the simulator's spring k x c tanh^2(x/L), c 0.04): its free
    flights misfit less than the clean recordings' limit (2.29, set by impacts the detector misses on other
    recordings), but here the detector finds the impacts the baseline's simulation says are visible, and the
    spring is named."""
    from impactdamper.cli.main import main

    csv, rig, sheet, truth, t = bc.write_for_test(tmp_path, 84)
    assert truth["label"] == "spring_nonlinearity"
    out = tmp_path / "d.json"
    assert main(["diagnose", str(csv), "--rig", str(rig), f"--json={out}"]) == 0
    d = json.loads(out.read_text())
    ff = d["baseline"]["groups"]["free_flight"]["misfit"]
    vis = d["baseline"]["impact_visibility"]
    assert verdict.FREE_FLIGHT_ALL_SEEN < ff < verdict.MISFIT_BY_SENSOR["displacement"]["free_flight"]
    assert vis["visible_fraction"] >= verdict.ALL_SEEN and vis["detected"] >= verdict.ALL_FOUND * vis["visible"]
    assert d["verdict"]["effect"] == "spring_nonlinearity", d["verdict"]["explanation"]


@pytest.mark.parametrize("seed", [2076, 2028])
def test_a_guides_drag_is_named_by_its_gain_where_every_impact_is_seen(tmp_path, seed):
    """Blind tune seeds 2076 (displacement) and 2028 (accelerometer), 0.1 %, the simulator's drag of the
    loose mass on its guide: every impact seen, the impact law misfits less than the clean recordings'
    limit (1.33 and 0.77 x noise), but the drag takes off more of it, fitted and held out, than any clean
    recording's impact-law candidate does (SEEN_STRONG_GAIN); named beside its rivals (a clearance, a
    restitution law) fitted with it."""
    from impactdamper.cli.main import main

    csv, rig, sheet, truth, t = bc.write_for_test(tmp_path, seed)
    assert truth["label"] == "secondary_friction"
    out = tmp_path / "d.json"
    assert main(["diagnose", str(csv), "--rig", str(rig), f"--json={out}"]) == 0
    d = json.loads(out.read_text())
    il = d["baseline"]["groups"]["impact_law"]["misfit"]
    assert il < verdict.MISFIT_BY_SENSOR[truth["sensor"]]["impact_law"]
    drag = next(c for c in d["candidates"] if c["effect"] == "secondary_friction")
    assert min(drag["gain"], drag["cv_gain"]) > verdict.SEEN_STRONG_GAIN > verdict.MIN_GAIN
    assert d["verdict"]["effect"] == "secondary_friction", d["verdict"]["explanation"]
