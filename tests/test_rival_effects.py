"""A wrong clearance and a speed-dependent restitution move the secondary's jumps alike, and on their
own both take up either's misfit (Delta BICs within 1 % of each other on blind seed 2130). Fitted
together, the one the simulator put in still adds beside the other, and the other adds nothing
beside it. Blind-catalogue recordings (tests/blind_catalogue.py, its own simulator and effect forms:
a power-law or exponential restitution curve, a clearance off the sheet), tune-half seeds."""
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import blind_catalogue as bc  # noqa: E402

from impactdamper.runtime.diagnose import diagnose  # noqa: E402
from impactdamper.runtime.recording import load_recording  # noqa: E402


# seed 120 (a power law, p = 0.37): the curve the BIC prefers among restitution laws (2 nodes); its 4-node
# curve, a cliff between two close nodes, had left the clearance alone
@pytest.mark.parametrize("seed, label", [(2130, "clearance_asymmetry"), (120, "restitution_velocity")])
def test_the_simulators_effect_is_the_one_that_adds_beside_its_rival(tmp_path, seed, label):
    csv, rig, sheet, truth, t = bc.write_for_test(tmp_path, seed)
    assert truth["label"] == label
    d = diagnose(load_recording(csv, rig))
    cands = {c["effect"]: c for c in d["candidates"]}
    rival = "restitution_velocity" if label == "clearance_asymmetry" else "clearance_asymmetry"
    assert d["verdict"]["effect"] == label
    if label == "clearance_asymmetry" and not cands[rival]["applicable"]:
        # the restitution curve that would take up the wrong clearance needs an impact that gives energy
        assert "above 1 an impact gives energy" in cands[rival]["note"], cands[rival]
    else:
        assert cands[label]["accepted"] and cands[rival]["accepted"]  # each alone would explain it
        b = cands[label]["beside_other"]
        assert b["other"] == rival and b["delta_bic"] > 10 >= b["other_delta_bic"]
    if label == "clearance_asymmetry":  # the sheet's clearance is off by the truth's factor
        true_over_sheet = truth["true"]["d"] / sheet["clearance_m"]
        assert abs(cands[label]["params"]["clearance_over_sheet"] / true_over_sheet - 1) < 0.02


def test_a_guides_drag_adds_beside_a_clearance_that_also_takes_it_up(tmp_path):
    """Blind seed 2078 (accelerometer, 0.3 %; the simulator's drag Coulomb mu 0.063 plus viscous): a
    clearance alone also takes up much of the misfit; fitted together, the drag adds beside the clearance
    and the clearance adds nothing beside the drag, so the drag is named."""
    csv, rig, sheet, truth, t = bc.write_for_test(tmp_path, 2078)
    assert truth["label"] == "secondary_friction"
    d = diagnose(load_recording(csv, rig))
    cands = {c["effect"]: c for c in d["candidates"]}
    assert d["verdict"]["effect"] == "secondary_friction"
    assert cands["clearance_asymmetry"]["accepted"]
    drag = cands["secondary_friction"]
    # (a restitution curve takes it up too: the drag is fitted beside each rival, the comparisons all kept)
    b = next(x for x in [drag["beside_other"]] + drag.get("beside_earlier", []) if x["other"] == "clearance_asymmetry")
    assert b["delta_bic"] > 10 >= b["other_delta_bic"]
    assert cands["clearance_asymmetry"]["beside_other"]["named"] is False


@pytest.mark.parametrize("seed", [2028, 60])
def test_a_viscous_drag_is_fitted_as_one(tmp_path, seed):
    """Blind seeds 2028 and 60 (accelerometers, 0.1 %): the simulator's drag is purely viscous,
    c / (m omega) 0.094 and 0.36; the drag candidate picks a viscous law (alone or beside a dry part
    that stays small) and its c to 25 %. A dry drag alone, the old candidate, found mu = 0 on such
    recordings of the tune halves."""
    from impactdamper.runtime.baseline import build_context
    from impactdamper.runtime.guide_drag import candidate as candidate_secondary_friction

    csv, rig, sheet, truth, t = bc.write_for_test(tmp_path, seed)
    drag = truth["true"]["drag"]
    assert truth["label"] == "secondary_friction" and drag["mu"] == 0
    c_true = truth["strength"]  # c / (m omega), tests/blind_catalogue.py
    res = candidate_secondary_friction(build_context(load_recording(csv, rig)))
    p = res["params"]
    assert "c_over_m_omega" in p, p
    assert abs(p["c_over_m_omega"] / c_true - 1) < 0.25, (p, c_true)
    assert p.get("mu", 0.0) < 0.05  # the blind catalogue's dry drags: mu 0.03-0.25


@pytest.mark.xfail(strict=True, reason=bc.RECORDING_CHANGED + "; seed 2136: the clearance adds -1.9 Delta BIC beside the curve, no longer the sliver of > 10 this test is about")
def test_a_rival_taking_up_a_sliver_beside_a_strong_law_does_not_hide_it(tmp_path):
    """Blind seed 2136 (accelerometer, 0.1 %; an exponential restitution curve): fitted together, the curve
    adds thousands of Delta BIC beside the clearance, the clearance a few tens beside it (the curve's form
    is not the simulator's): the curve is named, as its rival takes up under 5 % of what it adds."""
    csv, rig, sheet, truth, t = bc.write_for_test(tmp_path, 2136)
    assert truth["label"] == "restitution_velocity"
    d = diagnose(load_recording(csv, rig))
    b = next(c for c in d["candidates"] if c["effect"] == "restitution_velocity")["beside_other"]
    assert b["other"] == "clearance_asymmetry" and b["other_delta_bic"] > 10  # the absolute rule alone: unexplained
    assert b["other_delta_bic"] < 0.05 * b["delta_bic"]
    assert d["verdict"]["effect"] == "restitution_velocity"


def test_a_rival_that_gains_as_much_is_compared_whatever_its_delta_bic():
    """rivals.rival_of: a restitution curve that takes up at least as much of the impact law's RMS as the
    clearance named, fitted and held out, rivals it though its parameters cost it the BIC (the numbers of
    the spent held-out bc4457: misfit 0.23, the curve's Delta BIC 0.3); one that gains less does not."""
    from impactdamper.runtime.rivals import rival_of

    best = dict(effect="clearance_asymmetry", applicable=True, delta_bic=11.5, gain=0.62, cv_gain=0.47)
    curve = dict(effect="restitution_velocity", applicable=True, delta_bic=0.3, gain=0.65, cv_gain=0.64)
    assert rival_of(best, [best, curve]) is curve
    for weaker in (dict(curve, cv_gain=0.40), dict(curve, gain=0.60)):
        assert rival_of(best, [best, weaker]) is None
    assert rival_of(best, [best, dict(curve, delta_bic=12.0, gain=0.2, cv_gain=0.1)])["delta_bic"] == 12.0


def test_a_slowest_node_above_one_is_left_out_beside_a_clearance():
    """rivals.comparable_nodes: a curve whose slowest node needs a restitution above 1 (no passive impact
    returns energy) is fitted beside the clearance without that node; a physical one keeps every node."""
    from impactdamper.runtime.rivals import comparable_nodes

    def curve(*pairs):
        p = {"nodes": len(pairs)}
        for j, (s, chi) in enumerate(pairs):
            p[f"speed_node{j + 1} (m/s)"], p[f"chi_node{j + 1}"] = s, chi
        return p

    assert list(comparable_nodes(curve((0.168, 1.277), (0.414, 0.758), (0.761, 0.573)))) == [0.414, 0.761]
    assert list(comparable_nodes(curve((0.168, 0.98), (0.414, 0.758)))) == [0.168, 0.414]
    assert list(comparable_nodes(curve((0.5, 0.9), (0.9, 1.02)))) == [0.5, 0.9]  # only the slowest node
    assert list(comparable_nodes(curve((0.3, 1.2)))) == [0.3]


def test_a_short_clearance_is_not_named_a_restitution_by_its_slowest_node(tmp_path):
    """Blind tune seed 2082: the clearance 20 % short of the sheet's (0.1 % noise, displacement). Alone, a
    3-node restitution curve (slowest node 1.28) and the clearance each take up the misfit; fitted together
    with the slowest node, the curve added Delta BIC 129 beside the clearance, which added 1 beside it, and
    the restitution was named (a false alarm). The curve is judged without that node (constant below its
    second node), and fitted together over the impacts no fit calls an outlier, the clearance adds beside
    the curve and the curve nothing beside it: the clearance is named, to 1 % of the truth's ratio."""
    csv, rig, sheet, truth, t = bc.write_for_test(tmp_path, 2082)
    assert truth["label"] == "clearance_asymmetry"
    d = diagnose(load_recording(csv, rig))
    cands = {c["effect"]: c for c in d["candidates"]}
    rest = cands["restitution_velocity"]
    assert rest["params"]["chi_node1"] <= 1 and "slowest node" in rest["note"]  # the output says what was left out
    b = cands["clearance_asymmetry"]["beside_other"]
    assert b["other"] == "restitution_velocity" and b["delta_bic"] > 10 >= b["other_delta_bic"]
    assert d["verdict"]["effect"] == "clearance_asymmetry", d["verdict"]["explanation"]
    ratio = truth["true"]["d"] / sheet["clearance_m"]
    assert abs(cands["clearance_asymmetry"]["params"]["clearance_over_sheet"] / ratio - 1) < 0.01


def test_a_drag_and_a_restitution_curve_are_told_apart_and_the_drag_simulated_with_its_own_law(tmp_path):
    """Seed 4851 of the spent held-out half 4789-4913 (accelerometer, 0.3 %, third rig; the simulator's
    drag viscous, c / (m omega) 0.115, restitution 0.761): a 2-node restitution curve alone takes up half
    the impact law's misfit and had been named. Fitted together (rivals.ImpactLawPair), the drag adds beside
    the curve and the curve nothing beside the drag. Simulated, the drag goes with the impact law refitted on
    its dragged flights: the baseline's chi took up the flights' slowing (0.65), and with it the drag
    quenched the motion to a fifth of the recording's amplitude."""
    csv, rig, sheet, truth, t = bc.write_for_test(tmp_path, 4851)
    assert truth["label"] == "secondary_friction"
    d = diagnose(load_recording(csv, rig))
    cands = {c["effect"]: c for c in d["candidates"]}
    b = cands["secondary_friction"]["beside_other"]
    assert b["other"] == "restitution_velocity" and b["delta_bic"] > 10 >= b["other_delta_bic"]
    assert d["verdict"]["effect"] == "secondary_friction"
    assert abs(cands["secondary_friction"]["params"]["c_over_m_omega"] / truth["strength"] - 1) < 0.25
    sim = d["simulation_check"]
    aug, base = sim["augmented"], sim["baseline"]
    assert aug["rm_chi_from"] == "refitted on the dragged flights"
    e_true = truth["true"]["e"]
    assert abs(aug["chi"] - e_true) < 0.5 * abs(base["chi"] - e_true)  # the dragged flights' law is nearer the truth
    rec = sim["recording"]["cycle_amplitude_m"]
    assert 0.7 < aug["cycle_amplitude_m"] / rec < 1.5


def test_in_the_impact_law_a_rival_adding_under_two_fifths_does_not_hide_the_law():
    """rivals.told_apart with the impact law's share, on pairs of Delta BIC kept from blind verdicts (both
    adding beside each other): spent held-out bc6673's power-law restitution added 1064 beside the
    clearance, the clearance 221 beside it (the curve's nodes are not the simulator's power law): the
    restitution is the one. A true clearance that a curve takes up more than it does (bc6289: 57 against
    95) is told apart for neither, and so is a contact both take up (bc6381: 998 and 546)."""
    from impactdamper.runtime.rivals import IMPACT_LAW_RIVAL_SHARE, RIVAL_SHARE, told_apart

    assert told_apart(1064, 221, IMPACT_LAW_RIVAL_SHARE) and not told_apart(1064, 221, RIVAL_SHARE)
    assert not told_apart(95, 57, IMPACT_LAW_RIVAL_SHARE) and not told_apart(57, 95, IMPACT_LAW_RIVAL_SHARE)
    assert not told_apart(998, 546, IMPACT_LAW_RIVAL_SHARE) and not told_apart(546, 998, IMPACT_LAW_RIVAL_SHARE)
