"""The flight-path fit (runtime/flight_path.py) on recordings simulated here (solve_ivp, SI, the paper's
rig without a damper): eq. (6)'s flights reproduced to the noise, and a friction force beyond the cubic
recovered with its true strength, where the weak form's local force balance hardly sees it.

The added force is a Gaussian bump of the slip less its least-squares cubic over the slips the motion
visits (the blind catalogue's form, docs/blind_catalogue_design.md): nothing a refit of alpha, beta, gamma
can take up. Its size, 0.4 % of the kinetic friction at the belt speed, is the catalogue's lower range.
"""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from diagnose_catalogue import PAPER, write
from synthetic import cubic_friction

from impactdamper.runtime.baseline import build_context
from impactdamper.runtime.flight_path import FlightPath
from impactdamper.runtime.recording import load_recording

NOISE = 2.5e-5  # m: 0.1 % of the 25 mm amplitude
M, K, X0, V0 = PAPER["M"], PAPER["k"], PAPER["x0"], PAPER["V0"]
OMEGA = math.sqrt(K / M)
A1 = math.sqrt(-4 * PAPER["alpha"] / (3 * PAPER["gamma"]))  # eq. (11): the limit cycle's amplitude / x0
EPS = 0.004  # the bump's RMS beyond its cubic over the slips, / F(V0) = k x0
VEL = A1 * X0 * OMEGA  # the motion's velocity amplitude


def _bump_raw(s):
    return np.exp(-(((s - V0 - 0.3 * VEL) / (0.4 * VEL)) ** 2))


def _cubic_removed():
    """The bump less its least-squares cubic over slips V0 + VEL cos(theta), theta uniform (a sinusoid's
    time at each slip), scaled to RMS EPS k x0 there."""
    s = V0 + VEL * np.cos(np.linspace(0, 2 * np.pi, 4001)[:-1])
    B = np.column_stack([(s - V0) ** j for j in range(4)])
    p = np.linalg.lstsq(B, _bump_raw(s), rcond=None)[0]

    def rem(x):
        return _bump_raw(x) - np.column_stack([(np.asarray(x) - V0) ** j for j in range(4)]) @ p

    return lambda x: EPS * K * X0 * rem(np.atleast_1d(x)) / math.sqrt(np.mean(rem(s) ** 2))


EXTRA = _cubic_removed()


def _recording(tmp_path, extra, seed):
    F = cubic_friction(**PAPER)

    def rhs(t, y):
        f = F(V0 - y[1]) + (float(EXTRA(V0 - y[1])[0]) if extra else 0.0)
        return [y[1], (f - K * y[0]) / M]

    t = np.arange(16000) / 2000.0
    sol = solve_ivp(rhs, (0, t[-1]), [X0 * (1 + A1), 0.0], t_eval=t, method="DOP853", rtol=1e-11, atol=1e-14)
    Xn = sol.y[0] + NOISE * np.random.default_rng(seed).standard_normal(len(t))
    return build_context(load_recording(write(tmp_path, f"fp{int(extra)}{seed}", t, Xn, PAPER)))


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    return _recording(tmp_path_factory.mktemp("clean"), False, 3)


@pytest.fixture(scope="module")
def bumped(tmp_path_factory):
    return _recording(tmp_path_factory.mktemp("bump"), True, 4)


def test_clean_flights_are_reproduced_to_the_noise(clean):
    fp = FlightPath(clean)
    r, _ = fp.residual(None, fp.best_omega())
    # chi^2 / n of white noise over ~16000 samples less ~30 fitted terms: 1 within a few per cent
    assert abs(math.sqrt(fp.chi2(r) / fp.n) - 1) < 0.03


def test_a_friction_bump_beyond_the_cubic_has_its_strength_recovered(bumped, clean):
    for ctx, truth in ((bumped, 1.0), (clean, 0.0)):
        fp = FlightPath(ctx)
        # the true shape as one forcing column (force / k: eq. (6)'s h), at the recording's velocity
        g = EXTRA(V0 - ctx.v) / K
        w = fp.best_omega(g[:, None])
        r, theta = fp.residual(g[:, None], w)
        # its standard error from the projected design (white noise of known sigma)
        P, _ = fp._projected(np.column_stack([fp.forcing, g]), w)
        cov = np.linalg.pinv(P[fp.rows].T @ P[fp.rows]) * fp.sigma**2
        se = math.sqrt(cov[-1, -1])
        assert abs(theta[-1] - truth) < 3 * se, (theta[-1], se)
        assert se < 0.2  # the bump is resolved: 5 sigma or better at 0.1 % noise
    t = FlightPath(bumped).test(EXTRA(V0 - bumped.v)[:, None] / K)
    assert t["delta_bic"] > 25 and min(t["cv_gains"]) > 0


def test_the_candidates_own_basis_finds_it_on_the_path_and_not_on_a_clean_recording(bumped, clean):
    from impactdamper.runtime.candidates import FITTERS
    from impactdamper.runtime.flight_path import PATH_LAWS, path_evidence
    from impactdamper.runtime.verdict import score_candidate

    # the generated Chebyshev basis (orders 4..10 less their cubic), not the true shape, as diagnose
    # reports it (path_evidence on the scored candidates)
    out = {}
    for name, ctx in (("bumped", bumped), ("clean", clean)):
        cands = [score_candidate(ctx, e, FITTERS[e](ctx)) for e in PATH_LAWS]
        path_evidence(ctx, cands)
        out[name] = {c["effect"]: c["flight_path"] for c in cands}
    found = out["bumped"]["friction_higher_order"]
    assert found["delta_bic"] > 25 and min(found["cv_gains"]) > 0, found
    assert found["delta_bic"] > out["bumped"]["spring_nonlinearity"]["delta_bic"] + 10  # the law of u' it is
    assert all(r["delta_bic"] < 0 for r in out["clean"].values()), out["clean"]


def test_without_a_damper_the_path_does_not_name_the_bump(tmp_path):
    """On a rig without a damper the motion is close to a sinusoid (u'^2 = A^2 - u^2), so a law of u' moves
    the path as a law of u does: the path test still measures the bump (above), but no verdict is read off
    it there, and the weak form alone leaves the bump unnamed."""
    from impactdamper.runtime.diagnose import diagnose

    d = diagnose(_recording(tmp_path, True, 4).rec)
    assert d["verdict"]["effect"] == "none", d["verdict"]
    fp = {c["effect"]: c for c in d["candidates"]}["friction_higher_order"]["flight_path"]
    assert fp["delta_bic"] > 25 and not fp["named_by_it"] and "without impacts" in fp["note"]


def test_a_friction_law_named_by_its_path_where_impacts_are_mostly_seen(tmp_path):
    """Blind tune seed 24 (the paper's rig with a damper, 0.1 % noise, displacement; friction beyond the
    cubic, a dip of 0.75 % of F(V0) RMS, drawn by tests/blind_catalogue.py's own simulator): the weak form's
    candidate has Delta BIC under 10, the path names it against the recording's replicates."""
    import json

    from blind_catalogue import write_for_test

    from impactdamper.runtime.diagnose import diagnose

    csv, rig, _, truth, _ = write_for_test(tmp_path, 24)
    assert truth["label"] == "friction_higher_order" and truth["sensor"] == "displacement"
    d = json.loads(json.dumps(diagnose(load_recording(csv, rig))))
    assert d["verdict"]["effect"] == "friction_higher_order", d["verdict"]
    c = {c["effect"]: c for c in d["candidates"]}["friction_higher_order"]
    assert c["delta_bic"] < 10  # the weak form's own score: not what names it
    fp = c["flight_path"]
    assert fp["named_by_it"] and fp["delta_bic"] > fp["threshold"] >= 30
    assert max(fp["replicates"]) < 10  # the calibrated baseline's own simulations show nothing like it
    assert fp["drag_reaction_delta_bic"] < 10  # nor does a guide's drag's reaction on the primary
    assert "path of the free flights" in d["verdict"]["explanation"]


def test_the_path_tells_a_friction_law_from_a_spring_law_where_the_weak_form_cannot(tmp_path):
    """Spent held-out seed 6075 (the paper's rig with a damper, 0.3 % noise, displacement; friction beyond the
    cubic, drawn by tests/blind_catalogue.py's own simulator): the weak form's laws both take up the misfit
    and, fitted together, neither adds Delta BIC 10 beside the other (`unexplained` by the weak form alone);
    on the path the friction law reaches several times the spring law's, and the verdict says so. Since the
    free-flight noise is measured with the sheet's friction prior (baseline._free_flight_sigma) the weak
    form's spring law falls just short of Delta BIC 10 (9.8, the friction law 14.1) and the friction law is
    named without a tie; the path still puts the spring law under half the friction law's."""
    import json

    from blind_catalogue import write_for_test

    from impactdamper.runtime.diagnose import diagnose

    csv, rig, _, truth, _ = write_for_test(tmp_path, 6075)
    assert truth["label"] == "friction_higher_order" and truth["sensor"] == "displacement"
    d = json.loads(json.dumps(diagnose(load_recording(csv, rig))))
    assert d["verdict"]["effect"] == "friction_higher_order", d["verdict"]
    c = {c["effect"]: c for c in d["candidates"]}
    fp = c["friction_higher_order"]["flight_path"]
    assert c["spring_nonlinearity"]["flight_path"]["delta_bic"] < 0.5 * fp["delta_bic"]
    b = c["friction_higher_order"].get("beside_other")
    if b is None:  # the weak form's spring law not accepted: no tie to break
        assert not c["spring_nonlinearity"]["accepted"]
        return
    assert b["other"] == "spring_nonlinearity" and b["delta_bic"] < 10  # the weak form does not tell them apart
    assert fp["named_by_it"] and "not told apart" in fp["breaks_tie"]
    assert "not told apart" in d["verdict"]["explanation"]


def test_a_guides_drag_is_not_taken_for_a_friction_law_on_the_path(tmp_path):
    """Held-out seed 6189 (scored once with a9b3c15, its false alarm: a guide's drag on the third rig, 0.3 %
    noise, displacement, drawn by tests/blind_catalogue.py's own simulator) was named a friction law beyond
    the cubic by the path (Delta BIC 66, its replicates -1 at most), the drag candidate's own Delta BIC -7:
    the drag's reaction on the primary, c (v2 - v) + mu m g sign(v2 - v), moves the flights as a law of u'
    does. On the path that reaction reaches more than the friction law, so the path names nothing."""
    import json

    from blind_catalogue import write_for_test

    from impactdamper.runtime.diagnose import diagnose

    csv, rig, _, truth, _ = write_for_test(tmp_path, 6189)
    assert truth["label"] == "secondary_friction" and truth["sensor"] == "displacement"
    d = json.loads(json.dumps(diagnose(load_recording(csv, rig))))
    assert d["verdict"]["effect"] != "friction_higher_order", d["verdict"]
    fp = {c["effect"]: c for c in d["candidates"]}["friction_higher_order"]["flight_path"]
    assert fp["delta_bic"] > 30 and fp["drag_reaction_delta_bic"] > fp["delta_bic"]
    assert not fp["named_by_it"] and "drag's reaction" in fp["note"]
