"""Sweeps: the parallel path agrees with `simulate`, does not depend on threads, and the dask backend
gives the same rows."""
import csv

import numba
import pytest

from impactdamper.cli.main import main, parse_range
from impactdamper.runtime.params import InputError, Params
from impactdamper.runtime.simulate import simulate
from impactdamper.runtime.sweep import grid, sweep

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


def test_dask_backend_gives_identical_rows(local_rows):
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cl:
        rows = sweep(CASES, "numeric", periods=150, backend="dask", scheduler=cl.scheduler_address, chunk_size=4)
    assert rows == local_rows


def test_failures_are_rows_not_gaps(tmp_path):
    out = tmp_path / "a.csv"
    # d0 = 5: the solver finds no two-impact motion there; the case is still a row, with its reason
    assert main(["sweep", "--method", "analytic", "--d0", "1.0:5.0:2.0", "--rm", "0.08", "--chi", "0.8",
                 "--out", str(out), "--quiet"]) == 0
    rows = list(csv.DictReader(out.open()))
    assert [float(r["d0"]) for r in rows] == [1.0, 3.0, 5.0]
    assert rows[0]["status"] == "converged" and rows[2]["status"] == "no valid solution"
    assert rows[2]["Ac_over_Au"] == "" and "did not converge" in rows[2]["message"]


def test_ranges():
    assert parse_range("--d0", "0.2:0.4:0.1") == [0.2, 0.3, 0.4]  # stop included
    assert parse_range("--rm", "0.08,0.1") == [0.08, 0.1]
    with pytest.raises(InputError, match="start:stop:step"):
        parse_range("--d0", "0.4:0.2:0.1")
