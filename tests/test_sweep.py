"""Sweeps: the parallel path agrees with `simulate`, does not depend on threads, and the dask backend
gives the same rows."""
import csv
import os
import signal
import subprocess
import sys
import time

import numba
import pytest

from impactdamper.cli.main import main, parse_range
from impactdamper.runtime.params import InputError, Params, Rig
from impactdamper.runtime.simulate import simulate
from impactdamper.runtime.sweep import KEEP_EVENTS, grid, partial_path, read_csv, sweep, write_csv

CASES = grid([0.4, 1.0, 1.6], [0.08, 0.15], [0.8], starts=("limit-cycle", "rest"))


@pytest.fixture(scope="module")
def local_rows():
    return sweep(CASES, "numeric", periods=150)


def test_parallel_rows_equal_serial_simulate(local_rows):
    for case, row in zip(CASES[::5], local_rows[::5]):
        r = simulate(Params(d0=case["d0"], rm=case["rm"], chi=case["chi"]), start=case["start"], periods=150)
        assert (row["d0"], row["rm"], row["start"]) == (case["d0"], case["rm"], case["start"])
        assert row["amplitude"] == r.amplitude and row["Omega"] == r.Omega and row["pattern"] == r.pattern


def test_results_do_not_depend_on_thread_count(local_rows):
    n = numba.get_num_threads()
    try:
        one = sweep(CASES, "numeric", periods=150, threads=1, chunk_size=5)
    finally:
        numba.set_num_threads(n)
    assert one == local_rows


def test_dask_worker_killed_mid_sweep_costs_only_time(local_rows, tmp_path):
    """A worker process is killed (SIGKILL) after the first chunk comes back; its tasks run again on
    the other worker (or its restarted successor) and the CSV is the local backend's, byte for byte."""
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cl, \
            distributed.Client(cl) as client:
        pids = client.run(os.getpid)
        victim = next(iter(pids.values()))
        killed = []

        def kill_one(done, total):
            if not killed and done < total:
                os.kill(victim, signal.SIGKILL)
                killed.append(done)

        sweep(CASES, "numeric", periods=150, backend="dask", scheduler=client, chunk_size=2, progress=kill_one,
              out=tmp_path / "dask.csv")
    assert killed and killed[0] < len(CASES)
    with pytest.raises(ProcessLookupError):
        os.kill(victim, 0)
    write_csv(tmp_path / "local.csv", local_rows)
    assert (tmp_path / "dask.csv").read_bytes() == (tmp_path / "local.csv").read_bytes()


def _sweep_args(out, *extra):
    return ["sweep", "--method", "numeric", "--d0", "0.3:1.8:0.3", "--rm", "0.08,0.15", "--chi", "0.8",
            "--start", "limit-cycle,rest", "--periods", "300", "--out", str(out), "--quiet", *extra]


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    out = tmp_path_factory.mktemp("ref") / "grid.csv"
    assert main(_sweep_args(out, "--chunk", "5")) == 0
    return out.read_bytes()


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL], ids=["SIGINT", "SIGKILL"])
def test_killed_sweep_resumes_to_the_same_csv(tmp_path, sig, uninterrupted):
    """Kill a sweep (Ctrl-C or SIGKILL) once some rows are saved; --resume gives the uninterrupted CSV, byte
    for byte (rows ordered by case index)."""
    out = tmp_path / "grid.csv"
    part = partial_path(out)
    proc = subprocess.Popen([sys.executable, "-m", "impactdamper", *_sweep_args(out, "--chunk", "1", "--threads", "1")],
                            stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    t0 = time.time()
    while time.time() - t0 < 120:
        if part.exists() and part.read_text().count("\n") >= 3:  # header + 2 rows
            break
        assert proc.poll() is None, "the sweep finished before it could be interrupted"
        time.sleep(0.01)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert not out.exists()
    kept = part.read_text()
    assert kept.endswith("\n") and 3 <= kept.count("\n") < 25  # whole rows only, some missing
    if sig == signal.SIGINT:
        assert proc.returncode == 130 and "--resume" in err and "internal error" not in err
    # without --resume the partial file is not overwritten
    assert main(_sweep_args(out)) == 2 and part.read_text() == kept
    assert main(_sweep_args(out, "--resume", "--chunk", "3")) == 0
    assert out.read_bytes() == uninterrupted and not part.exists()


def test_resume_refuses_another_sweeps_rows(tmp_path):
    out = tmp_path / "g.csv"
    assert main(["sweep", "--method", "analytic", "--d0", "1.0,1.6", "--rm", "0.08", "--chi", "0.8", "--out", str(out),
                 "--quiet"]) == 0
    os.replace(out, partial_path(out))
    assert main(["sweep", "--method", "analytic", "--d0", "1.0,1.6", "--rm", "0.1", "--chi", "0.8", "--out", str(out),
                 "--quiet", "--resume"]) == 2
    assert main(["sweep", "--method", "analytic", "--d0", "1.0,1.6", "--rm", "0.08", "--chi", "0.8", "--out",
                 str(out), "--quiet", "--resume"]) == 0 and len(read_csv(out)) == 2


def test_rows_record_every_parameter_with_units(tmp_path):
    out = tmp_path / "r.csv"
    rig = Rig(M=2.0, k=800.0, x0=0.002)
    rows = sweep(grid([1.0], [0.1], [0.7]), "numeric", friction=dict(alpha=-0.05, beta=-0.01, gamma=0.01),
                 periods=100, out=out, rig=rig)
    head = out.read_text().splitlines()[0].split(",")
    for col in ("case", "d0_nondim", "rm_nondim", "chi_nondim", "alpha_nondim", "beta_nondim", "gamma_nondim",
                "periods_natural", "amplitude_nondim", "Omega_nondim", "rig_M_kg", "rig_k_N_per_m", "rig_x0_m",
                "clearance_d_mm", "amplitude_mm", "frequency_Hz"):
        assert col in head
    r = rows[0]
    assert (r["alpha"], r["beta"], r["gamma"], r["rig_x0_m"]) == (-0.05, -0.01, 0.01, 0.002)
    # SI from the definitions: x = u x0, f = Omega sqrt(k/M) / (2 pi), d = 2 d0 x0
    assert r["amplitude_mm"] == pytest.approx(r["amplitude"] * 2.0)
    assert r["frequency_Hz"] == pytest.approx(r["Omega"] * 20.0 / (2 * 3.141592653589793))
    assert r["clearance_d_mm"] == pytest.approx(4.0)


def test_no_truncation_when_a_case_has_many_impacts():
    """d0 = 0.01: about 51 impacts per cycle, over 5000 in the measured window, more than the sweep keeps
    (KEEP_EVENTS); the count must still be the simulation's."""
    case = dict(d0=0.01, rm=0.1, chi=0.95)
    sim = simulate(Params(**case), periods=400)
    assert sim.impacts_per_cycle * 100 * sim.Omega > KEEP_EVENTS  # the window holds more impacts than are kept
    row = sweep(grid([0.01], [0.1], [0.95]), "numeric", periods=400)[0]
    assert row["status"] == sim.status == "ok"
    assert row["impacts_per_cycle"] == sim.impacts_per_cycle and row["pattern"] == sim.pattern


def test_failures_are_rows_not_gaps(tmp_path):
    out = tmp_path / "a.csv"
    # d0 = 5: the solver finds no two-impact motion there; the case is still a row, with its reason
    assert main(["sweep", "--method", "analytic", "--d0", "1.0:5.0:2.0", "--rm", "0.08", "--chi", "0.8",
                 "--out", str(out), "--quiet"]) == 0
    rows = list(csv.DictReader(out.open()))
    assert [float(r["d0_nondim"]) for r in rows] == [1.0, 3.0, 5.0]
    assert rows[0]["status"] == "converged" and rows[2]["status"] == "no valid solution"
    assert rows[2]["Ac_over_Au"] == "" and "did not converge" in rows[2]["message"]


def test_ranges():
    assert parse_range("--d0", "0.2:0.4:0.1") == [0.2, 0.3, 0.4]  # stop included
    assert parse_range("--rm", "0.08,0.1") == [0.08, 0.1]
    with pytest.raises(InputError, match="start:stop:step"):
        parse_range("--d0", "0.4:0.2:0.1")


def test_wheel_for_dask_workers_holds_the_kernels(tmp_path):
    """`make wheel` runs `pip wheel --no-deps`: the wheel workers install must carry the generated kernels,
    the templates, the command and the dask extra."""
    import zipfile
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "-w", str(tmp_path), str(root)],
                   check=True, capture_output=True, cwd=tmp_path)
    (whl,) = tmp_path.glob("impactdamper-*.whl")
    names = zipfile.ZipFile(whl).namelist()
    for f in ("impactdamper/runtime/sweep.py", "impactdamper/generated/oscillator.py",
              "impactdamper/templates/numba_module.py.j2", "impactdamper/cli/main.py"):
        assert f in names
    meta = zipfile.ZipFile(whl).read(next(n for n in names if n.endswith("METADATA"))).decode()
    assert "Provides-Extra: dask" in meta
