"""Lyapunov exponents and the classification of the steady motion, against independent numbers."""
import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from impactdamper.cli.main import main
from impactdamper.runtime.lyapunov import batch_means, map_lyapunov, steady_motion
from impactdamper.runtime.params import Params


def test_logistic_map_at_r4_has_exponent_ln2():
    lam, (lo, hi) = map_lyapunov(lambda x: 4 * x * (1 - x), lambda x: 4 - 8 * x, 0.3, 100_000)
    assert lo < math.log(2) < hi and hi - lo < 0.01


def test_scaled_rotation_has_exponent_log_of_its_scale():
    A = 1.5 * np.array([[math.cos(1.0), -math.sin(1.0)], [math.sin(1.0), math.cos(1.0)]])
    lam, _ = map_lyapunov(lambda x: A @ x / np.linalg.norm(A @ x), lambda x: A, [1.0, 0.2], 500)
    assert lam == pytest.approx(math.log(1.5), rel=1e-12)


def test_batch_means_interval_covers_a_known_mean():
    rng = np.random.default_rng(5)
    mean, (lo, hi), est = batch_means(0.3 + rng.standard_normal(20_000), 1.0)
    assert lo < 0.3 < hi and len(est) == 10


def test_uncontrolled_limit_cycle_exponents_are_zero_and_eq10_slope():
    # eq. (10): A' = -A/2 (alpha + 3/4 gamma A^2); its slope at A1 is alpha (first-order averaging).
    # Independently of averaging: the two exponents of a planar flow sum to the mean divergence
    # -<dh/dv> over the cycle, computed here by solve_ivp with the friction law written out.
    p = Params(d0=1.0, rm=0.0, chi=0.8)
    V0 = np.zeros((4, 2))
    V0[0, 0] = V0[1, 1] = 1.0  # the primary's plane (the free secondary adds two zero exponents)
    m = steady_motion(p, transient=50, periods=600, k=2, V0=V0)
    assert m.cls == "periodic"
    assert abs(m.exponents[0]) < 2e-3
    assert m.exponents[1] == pytest.approx(p.alpha, rel=0.05)
    al, be, ga = p.alpha, p.beta, p.gamma

    def f(t, z):
        x, v, div = z
        return [v, -x - (al * v - be * v * v + ga * v**3), -(al - 2 * be * v + 3 * ga * v * v)]

    z = solve_ivp(f, (0, 400), [2.46, 0, 0], rtol=1e-10, atol=1e-12).y[:, -1]
    # on the cycle: the divergence averaged over 200 natural periods
    sol = solve_ivp(f, (0, 200 * 2 * math.pi), [z[0], z[1], 0.0], rtol=1e-10, atol=1e-12)
    mean_div = sol.y[2, -1] / sol.t[-1]
    assert m.exponents[0] + m.exponents[1] == pytest.approx(mean_div, rel=0.01)


def test_stable_orbit_second_exponent_is_its_floquet_multiplier():
    # at d0 = 0.4, rm = 0.15, chi = 0.8 the motion is the stable RRRLLL orbit; its leading Floquet
    # multiplier (0.8291, period 2 pi / 0.924933, from `orbit`'s shooting) gives the second exponent
    m = steady_motion(Params(d0=0.4, rm=0.15, chi=0.8), periods=1000, k=2)
    assert m.cls == "periodic" and m.period_impacts == 6 and sorted(m.pattern) == sorted("RRRLLL")
    assert m.ci[0] < 0 < m.ci[1]
    assert m.exponents[1] == pytest.approx(math.log(0.8291) * 0.924933 / (2 * math.pi), rel=0.1)


@pytest.mark.parametrize("d0,rm,chi,independent", [(1.6, 0.08, 0.8, 0.034), (2.0, 0.1, 0.5, 0.11)])
def test_chaotic_exponent_matches_the_issues_two_trajectory_estimate(d0, rm, chi, independent):
    # the issue's independent estimates (two nearby trajectories, 1000 periods after 200)
    m = steady_motion(Params(d0=d0, rm=rm, chi=chi))
    assert m.cls == "chaotic"
    assert m.ci[0] > 0
    assert m.lyapunov == pytest.approx(independent, abs=0.15 * independent + (m.ci[1] - m.ci[0]))


def test_simulate_json_has_the_motion(capsys):
    assert main(["simulate", "--d0", "1.6", "--rm", "0.08", "--chi", "0.8", "--periods", "200",
                 "--lyapunov-periods", "400", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["motion"]["class"] == "chaotic" and d["motion"]["ci"][0] > 0 and d["motion"]["lyapunov"] > 0


@pytest.mark.parametrize("friction", [[], ["--alpha", "-0.2", "--beta", "0", "--gamma", "0.05"]])
def test_simulate_without_damper_mass_gives_the_limit_cycles_zero_exponent(capsys, friction):
    # rm = 0: the secondary drifts freely (x2'' = 0), a tangent along it grows linearly and gave a spurious
    # lambda_max ~ log(t)/t (0.00136 at 1000 periods, whatever the friction law); the limit cycle's is 0
    assert main(["simulate", "--d0", "1", "--rm", "0", "--chi", "0.8", "--periods", "200",
                 "--lyapunov-periods", "1000", "--json"] + friction) == 0
    m = json.loads(capsys.readouterr().out)["motion"]
    assert m["class"] == "periodic" and abs(m["lyapunov"]) < 4e-4 and m["ci"][0] <= 0 <= m["ci"][1]
