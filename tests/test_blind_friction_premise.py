"""tests/blind_friction_premise.best_cubic: the least-squares cubic friction over a run's slips, checked
against numpy's polyfit (an independent solver) and against the cases where the answer is known."""
import numpy as np
import pytest

import blind_catalogue as bc
from blind_friction_premise import best_cubic

N = 400  # samples of a 0.2 s run: the fit needs the slips, not a long motion


def _system(extra):
    base = bc.draw_base(np.random.default_rng(5), "none")
    for k in ("rm", "d0", "chi"):  # no damper: a smooth run is enough for the slips
        base.pop(k, None)
    sys_ = bc.build(base, extra)
    x0 = sys_.x0
    y0 = [x0 * 1.5, 0.0, 0.0, 0.0]
    return sys_, bc._run(sys_, y0, 0.05, N, no_stick=False)


def test_a_cubic_friction_is_its_own_best_cubic():
    sys_, on = _system(None)
    fitted, beyond, added = best_cubic(sys_, on, N)
    for k in ("F0", "F1", "F2", "F3"):
        assert getattr(fitted, k) == pytest.approx(getattr(sys_, k), rel=1e-7, abs=1e-9 * abs(sys_.F0))
    assert beyond < 1e-9 * sys_.F0 and added == 0.0


def test_the_best_cubic_is_polyfits_and_leaves_less_than_the_taylor_cubic():
    sys0, _ = _system(None)
    extra = {"friction_extra": {"form": "stribeck_exp", "w": 0.7 * sys0.V0, "eps": 0.05, "norm": 1.0}}
    sys_, on = _system(extra)
    fitted, beyond, added = best_cubic(sys_, on, N)
    s = sys_.V0 - on.y[1][1: 2 * N + 1: 2]
    F = np.array([sys_.kinetic(float(si)) for si in s])
    c = np.polyfit(s - sys_.V0, F, 3)[::-1]  # F ~ c0 + c1 ds + c2 ds^2 + c3 ds^3
    assert fitted.F0 == pytest.approx(c[0], rel=1e-8)
    assert fitted.F1 == pytest.approx(c[1], rel=1e-6)
    assert fitted.F2 == pytest.approx(2 * c[2], rel=1e-6)
    assert fitted.F3 == pytest.approx(6 * c[3], rel=1e-5)
    resid = F - np.polyval(c[::-1], s - sys_.V0)
    assert beyond == pytest.approx(float(np.sqrt(np.mean(resid ** 2))), rel=1e-6)
    # the Taylor cubic leaves exactly the added shape; the least-squares one leaves less
    assert 0 < beyond < added
