"""Bad input: each case gives one `error:` line naming what is wrong, exit status 2, no traceback, no file."""
import json

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from impactdamper.cli.main import main

RIG = {"primary_mass_kg": 0.56, "spring_stiffness_N_per_m": 763.0}


def _recording(tmp_path, body=None, rig=RIG, name="rec", n=200):
    csv = tmp_path / f"{name}.csv"
    if body is None:
        t = np.arange(n) / 256
        body = "time_s,displacement_m\n" + "".join(f"{a:.6f},{0.01 + 0.02 * np.cos(37 * a):.6f}\n" for a in t)
    csv.write_bytes(body if isinstance(body, bytes) else body.encode())
    if rig is not None:
        (tmp_path / f"{name}.json").write_text(rig if isinstance(rig, str) else json.dumps(rig))
    return csv


def _good_lines(n=200):
    t = np.arange(n) / 256
    return [f"{a:.6f},{0.01 + 0.02 * np.cos(37 * a):.6f}" for a in t]


def _with_line(k, text, n=200):
    lines = _good_lines(n)
    lines[k] = text
    return "time_s,displacement_m\n" + "\n".join(lines) + "\n"


def run(argv, capsys):
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's usage errors exit with 2
        code = exc.code
    err = capsys.readouterr().err
    return code, err


# (argv builder, message fragment) for the numeric options
CLI_CASES = [
    (["solve", "--d0", "abc", "--rm", "0.1", "--chi", "0.8"], "d0 must be a number"),
    (["solve", "--d0", "-1", "--rm", "0.1", "--chi", "0.8"], "d0 must be > 0"),
    (["solve", "--d0", "1", "--rm", "0.1", "--chi", "1.5"], "chi must be <= 1"),
    (["solve", "--d0", "1", "--rm", "0.1", "--chi", "0"], "chi must be > 0"),
    (["solve", "--d0", "1", "--rm", "-0.1", "--chi", "0.8"], "rm must be >= 0"),
    (["simulate", "--d0", "nan", "--rm", "0.1", "--chi", "0.8"], "d0 must be finite"),
    (["simulate", "--d0", "1", "--rm", "0.1", "--chi", "0.8", "--periods", "0"], "periods must be > 0"),
    (["simulate", "--d0", "1", "--rm", "0.1", "--chi", "0.8", "--start", "1,2,3"], "four numbers x1,y1,x2,y2"),
    (["simulate", "--d0", "1", "--rm", "0.1", "--chi", "0.8", "--start", "0,0,3,0"], "outside the walls"),
    (["solve", "--d0", "1", "--rm", "0.1", "--chi", "0.8", "--alpha", "0.05"], "alpha < 0 < gamma"),
    (["orbit", "--d0", "1.6", "--rm", "0.08", "--chi", "0.8", "--pattern", "LX"], "--pattern must be"),
    (["orbit", "--d0", "1.6", "--rm", "0.08", "--chi", "0.8", "--guess", "1,2"], "--guess must be"),
    (["sweep", "--d0", "2:1:0.1", "--rm", "0.1", "--chi", "0.8", "--out", "x.csv"], "start:stop:step"),
    (["sweep", "--d0", "1", "--rm", "0.1", "--chi", "0.5,1.2", "--out", "x.csv"], "--chi: every value must be in (0, 1]"),
    (["sweep", "--d0", "1", "--rm", "0.1", "--chi", "0.8", "--out", "x.csv", "--backend", "dask"], "--scheduler"),
    (["sweep", "--d0", "1", "--rm", "0.1", "--chi", "0.8", "--out", "x.csv", "--threads", "0"], "threads must be >= 1"),
    (["simulate", "--d0", "1", "--rm", "0.1", "--chi", "0.8", "--starts", "two"], "starts must be a whole number"),
    (["solve", "--d0", "1", "--rm", "0.1", "--chi", "0.8", "--json=."], "is a folder; the output needs a file name"),
]


@pytest.mark.parametrize("argv,message", CLI_CASES, ids=[" ".join(a[:1] + a[1:][-2:]) for a, _ in CLI_CASES])
def test_bad_option(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, err = run(argv, capsys)
    assert code == 2
    assert err.startswith("error:") and message in err, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "x.csv").exists()


# (recording body or None, rig sheet, message fragment)
REC_CASES = [
    ("", RIG, "is empty"),
    (b"\x00\x01\x02binary\x00" * 20, RIG, "looks binary"),
    ("t,displacement_m\n0,1\n", RIG, "no 'time_s' column"),
    ("time_s,force_N\n0,1\n", RIG, "needs a 'displacement_m' or 'acceleration_m_per_s2' column"),
    (_with_line(50, "0.195312,abc"), RIG, "line 52: column displacement_m: 'abc' is not a number"),
    (_with_line(10, "0.039062,nan"), RIG, "line 12: column displacement_m: 'nan'"),
    (_with_line(10, "0.039062,inf"), RIG, "line 12: column displacement_m: 'inf'"),
    (_with_line(20, "0.01,0.01"), RIG, "line 22: time_s = 0.01 is not after the previous"),
    (_with_line(20, "0.074219,0.01"), RIG, "line 22: time_s = 0.074219 is a duplicate time stamp"),
    ("time_s,displacement_m\n" + "\n".join(_good_lines(20)) + "\n", RIG, "20 valid samples; at least 64"),
    (_with_line(5, "0.019531"), RIG, "line 7: 1 fields, the header has 2"),
    (None, "{not json", "invalid JSON at line 1, column 2"),
    (None, "[1, 2]", "must be a JSON object"),
    (None, {"spring_stiffness_N_per_m": 763.0}, "missing required key 'primary_mass_kg'"),
    (None, {"primary_mass_kg": 0.56, "spring_stiffness_N_per_m": "763"}, 'spring_stiffness_N_per_m must be a number'),
    (None, {"primary_mass_kg": -0.56, "spring_stiffness_N_per_m": 763.0}, "primary_mass_kg must be > 0"),
    (None, RIG | {"secondary_mass_kg": 0.05, "restitution": 0.7}, "needs clearance_m"),
    (None, RIG | {"secondary_mass_kg": 0.05, "clearance_m": 0.02, "restitution": 1.5}, "restitution must satisfy 0 < chi <= 1"),
    (None, RIG | {"friction": {"alpha": -0.04, "beta": 0.0}}, "friction is missing 'gamma'"),
    (None, RIG | {"primary_mass_kg": True}, "primary_mass_kg must be a number"),
]


@pytest.mark.parametrize("body,rig,message", REC_CASES, ids=[m[:40] for *_, m in REC_CASES])
def test_bad_recording_or_rig_sheet(body, rig, message, capsys, tmp_path):
    csv = _recording(tmp_path, body, rig)
    out = tmp_path / "fit.json"
    code, err = run(["identify", str(csv), f"--json={out}"], capsys)
    assert code == 2, err
    assert err.startswith("error:") and message in err, err
    assert str(tmp_path) in err  # names the file
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not out.exists() and not list(tmp_path.glob(".*.tmp"))


def test_missing_files_are_named(capsys, tmp_path):
    code, err = run(["identify", str(tmp_path / "none.csv")], capsys)
    assert code == 2 and "none.csv: no such CSV file" in err
    csv = _recording(tmp_path, rig=None)
    code, err = run(["identify", str(csv)], capsys)
    assert code == 2 and "rec.json is not beside it" in err and "--rig" in err
    code, err = run(["convert", "colas2019", str(tmp_path / "data.mat"), "--out", str(tmp_path)], capsys)
    assert code == 2 and "data.mat: no such file" in err  # missing first, whatever the name
    (tmp_path / "data.mat").write_bytes(b"")
    code, err = run(["convert", "colas2019", str(tmp_path / "data.mat"), "--out", str(tmp_path)], capsys)
    assert code == 2 and "must carry k and V" in err
    code, err = run(["convert", "colas2019", str(tmp_path / "k10Nm_v5.mat"), "--out", str(tmp_path)], capsys)
    assert code == 2 and "no such file" in err


def test_drop_bad_rows_skips_and_warns(capsys, tmp_path):
    body = _with_line(10, "0.039062,nan")
    csv = _recording(tmp_path, body, RIG)
    code = main(["identify", str(csv), "--drop-bad-rows", f"--json={tmp_path / 'fit.json'}"])
    err = capsys.readouterr().err
    assert code == 0
    assert "warning:" in err and "dropped 1 bad row(s) at line(s) 12" in err


def test_failed_run_keeps_the_good_earlier_result(capsys, tmp_path):
    out = tmp_path / "solve.json"
    assert main(["solve", "--d0", "1.6", "--rm", "0.08", "--chi", "0.8", f"--json={out}"]) == 0
    good = out.read_text()
    assert main(["simulate", "--d0", "1.6", "--rm", "0.08", "--chi", "0.8", "--start", "bad", f"--json={out}"]) == 2
    assert out.read_text() == good


def test_suspicious_input_warns(capsys, tmp_path):
    t = np.arange(4000) / 256
    mm = "time_s,displacement_m\n" + "".join(f"{a:.6f},{10 + 20 * np.cos(37 * a):.6f}\n" for a in t)
    from impactdamper.runtime.recording import load_recording

    rec = load_recording(_recording(tmp_path, mm, RIG, name="mm"))
    assert any("millimetres labelled as metres" in w for w in rec.warnings)
    slow = "time_s,displacement_m\n" + "".join(f"{a / 20:.6f},{0.01 + 0.02 * np.cos(37 * a / 20):.6f}\n"
                                               for a in range(200))
    rec = load_recording(_recording(tmp_path, slow, RIG, name="slow"))
    assert any("under 20 samples per natural period" in w for w in rec.warnings)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.binary(max_size=400))
def test_loader_never_crashes_on_random_bytes(tmp_path, data):
    from impactdamper.runtime.params import InputError
    from impactdamper.runtime.recording import load_recording

    p = tmp_path / "fuzz.csv"
    p.write_bytes(data)
    try:
        load_recording(p, need_rig=False)
    except InputError:
        pass


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.lists(st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr),
                                   st.text(alphabet="0123456789.,-eE naif\"", max_size=8)), min_size=1, max_size=4),
                max_size=80))
def test_loader_never_crashes_on_random_csv_text(tmp_path, rows):
    from impactdamper.runtime.params import InputError
    from impactdamper.runtime.recording import load_recording

    p = tmp_path / "fuzz.csv"
    p.write_text("time_s,displacement_m\n" + "\n".join(",".join(r) for r in rows))
    try:
        rec = load_recording(p, need_rig=False)
        assert np.all(np.diff(rec.time) > 0) and np.all(np.isfinite(rec.displacement))
    except InputError:
        pass


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.text(max_size=200))
def test_rig_loader_never_crashes_on_random_text(tmp_path, text):
    from impactdamper.runtime.params import InputError
    from impactdamper.runtime.recording import load_rig

    p = tmp_path / "fuzz.json"
    p.write_text(text)
    try:
        load_rig(p)
    except InputError:
        pass
