"""A forgiving CLI (issue 12, item 4): misspellings named, --json[=OUT] that cannot swallow a positional, no folder
made for a mistyped path, files per umask, progress without `\\r` off a terminal, --version, and recordings in other
dialects, units and file types read with a warning saying what was done."""
import json
import os
import sys
from importlib.metadata import version

import numpy as np
import pytest

from impactdamper.cli.main import main
from impactdamper.runtime.params import InputError
from impactdamper.runtime.paths import stickslip_data
from impactdamper.runtime.recording import load_recording

RIG = {"primary_mass_kg": 0.56, "spring_stiffness_N_per_m": 763.0}


def run(argv, capsys):
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse exits on usage errors
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


# --- did you mean ------------------------------------------------------------------------------
@pytest.mark.parametrize("argv,hint", [
    (["simulate", "--d0", "1", "--mr", "0.08", "--chi", "0.8"], "unknown option --mr (did you mean --rm?)"),
    (["simulate", "--d0", "1", "--rm", "0", "--chi", "0.8", "--perods", "10"], "did you mean --periods?"),
    (["solve", "--d0", "1", "--rm", "0.1", "--chii", "0.8"], "did you mean --chi?"),
    (["simulat", "--d0", "1"], "did you mean 'simulate'?"),
    (["identify", "x.csv", "--rgi", "r.json"], "did you mean --rig?"),
])
def test_misspelled_option_is_named(argv, hint, capsys):
    code, out, err = run(argv, capsys)
    assert code == 2
    assert err.startswith("error:") and err.count("\n") == 1 and hint in err, err


def test_misspelled_rig_key_is_named(tmp_path, capsys):
    t = np.arange(200) / 200.0
    (tmp_path / "r.csv").write_text("time_s,displacement_m\n" + "".join(f"{a},{np.sin(20 * a)}\n" for a in t))
    (tmp_path / "r.json").write_text(json.dumps({"primary_mass_kg": 0.56, "spring_stifness_N_per_m": 763.0}))
    code, out, err = run(["identify", str(tmp_path / "r.csv")], capsys)
    assert code == 2
    assert "missing required key 'spring_stiffness_N_per_m'" in err and "'spring_stifness_N_per_m': a misspelling" in err
    (tmp_path / "r.json").write_text(json.dumps(dict(RIG, clearence_m=0.01)))
    rec = load_recording(tmp_path / "r.csv")
    assert any("'clearence_m'" in w and "did you mean 'clearance_m'?" in w for w in rec.warnings)


# --- --json -------------------------------------------------------------------------------------
def test_bare_json_does_not_swallow_a_positional(tmp_path, capsys):
    mat = stickslip_data() / "k1002Nm_v4300.mat"
    code, out, err = run(["convert", "--json", "colas2019", str(mat), "--out", str(tmp_path)], capsys)
    assert code == 0, err
    assert json.loads(out)["csv"].endswith("k1002Nm_v4300.csv")
    code, out, err = run(["convert", "colas2019", str(mat), "--out", str(tmp_path), f"--json={tmp_path / 'c.json'}"],
                         capsys)
    assert code == 0 and json.loads((tmp_path / "c.json").read_text())["rig"].endswith(".json")


def test_json_out_to_a_missing_folder_is_an_error_and_creates_nothing(tmp_path, capsys):
    target = tmp_path / "nonexistent" / "dir" / "out.json"
    code, out, err = run(["limit-cycle", f"--json={target}"], capsys)
    assert code == 2 and "does not exist" in err
    assert not (tmp_path / "nonexistent").exists()
    code, out, err = run(["limit-cycle", "--json="], capsys)
    assert code == 2 and "needs a file name" in err


def test_json_out_still_works_where_it_cannot_be_ambiguous(tmp_path, capsys):
    code, out, err = run(["limit-cycle", "--json", str(tmp_path / "lc.json")], capsys)
    assert code == 0
    assert json.loads((tmp_path / "lc.json").read_text())["A1"] > 0


@pytest.mark.parametrize("mask,mode", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_output_files_follow_the_umask(tmp_path, capsys, mask, mode):
    old = os.umask(mask)
    try:
        assert run(["limit-cycle", f"--json={tmp_path / 'lc.json'}"], capsys)[0] == 0
    finally:
        os.umask(old)
    assert (tmp_path / "lc.json").stat().st_mode & 0o777 == mode


def test_progress_has_no_carriage_return_off_a_terminal(capsys):
    code, out, err = run(["simulate", "--d0", "1.6", "--rm", "0.08", "--chi", "0.8", "--periods", "20",
                          "--starts", "2"], capsys)
    assert code == 0 and "steady state" in out
    assert "\r" not in err and "starts" in err


def test_version(capsys):
    code, out, err = run(["--version"], capsys)
    assert code == 0 and out.strip() == f"impactdamper {version('impactdamper')}"


# --- recordings in other forms ------------------------------------------------------------------
T = np.arange(400) / 1000.0  # s
X = 0.003 * np.sin(2 * np.pi * 5 * T) + 0.001  # m


def _text(delim, tcol, xcol, tf, xf, comments=True):
    lines = ["# rig: bench 3", "# exported by a logger"] if comments else []
    lines.append(delim.join([tcol, xcol]))
    for i, (t, x) in enumerate(zip(T, X)):
        lines.append(delim.join([repr(float(t / tf)), repr(float(x / xf))]))
        if comments and i == 100:
            lines.append("# a note in the middle")
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("delim,word", [(",", None), (";", "semicolon"), ("\t", "tab"), ("   ", "spaces")])
@pytest.mark.parametrize("tcol,tf,xcol,xf", [("time_s", 1, "displacement_m", 1), ("time_ms", 1e-3, "displacement_mm", 1e-3),
                                             ("time_us", 1e-6, "displacement_um", 1e-6)])
def test_dialects_and_unit_suffixes(tmp_path, delim, word, tcol, tf, xcol, xf):
    path = tmp_path / "r.csv"
    path.write_text(_text(delim, tcol, xcol, tf, xf))
    (tmp_path / "r.json").write_text(json.dumps(RIG))
    rec = load_recording(path)
    np.testing.assert_allclose(rec.time, T, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(rec.displacement, X, rtol=1e-12)
    joined = " | ".join(rec.warnings)
    assert "skipped 3 comment line(s)" in joined
    if word:
        assert word in joined
    for col in (tcol, xcol):
        if not col.endswith(("_s", "_m")):
            assert f"column {col!r} converted to" in joined


def test_acceleration_in_g(tmp_path):
    a = -(2 * np.pi * 5) ** 2 * (X - 0.001)
    path = tmp_path / "r.csv"
    path.write_text("time_s,acceleration_g\n" + "".join(f"{float(t)!r},{float(v / 9.80665)!r}\n" for t, v in zip(T, a)))
    (tmp_path / "r.json").write_text(json.dumps(RIG))
    rec = load_recording(path)
    np.testing.assert_allclose(rec.acceleration, a, rtol=1e-12)
    assert any("acceleration_g" in w and "x 9.80665" in w for w in rec.warnings)


def test_bad_cell_named_with_its_original_column(tmp_path):
    body = _text(";", "time_ms", "displacement_mm", 1e-3, 1e-3, comments=False).splitlines()
    body[10] = "9.0;oops"
    (tmp_path / "r.csv").write_text("\n".join(body) + "\n")
    (tmp_path / "r.json").write_text(json.dumps(RIG))
    with pytest.raises(InputError, match=r"line 11: column displacement_mm: 'oops' is not a number"):
        load_recording(tmp_path / "r.csv")


def test_npz_recording(tmp_path):
    np.savez(tmp_path / "r.npz", time_s=T, displacement_um=X * 1e6)
    (tmp_path / "r.json").write_text(json.dumps(RIG))
    rec = load_recording(tmp_path / "r.npz")
    np.testing.assert_allclose(rec.displacement, X, rtol=1e-12)
    assert any("displacement_um" in w for w in rec.warnings)
    bad = X.copy()
    bad[4] = np.nan
    np.savez(tmp_path / "r.npz", time_s=T, displacement_m=bad)
    with pytest.raises(InputError, match=r"row 5: column displacement_m"):
        load_recording(tmp_path / "r.npz")
    (tmp_path / "r.npz").write_bytes(b"PK\x03\x04 not really a zip")
    with pytest.raises(InputError, match="not a readable .npz"):
        load_recording(tmp_path / "r.npz")


def test_parquet_recording(tmp_path):
    pa = pytest.importorskip("pyarrow")
    import pyarrow.parquet as pq

    pq.write_table(pa.table({"time_ms": T * 1e3, "displacement_m": X}), tmp_path / "r.parquet")
    (tmp_path / "r.json").write_text(json.dumps(RIG))
    rec = load_recording(tmp_path / "r.parquet")
    np.testing.assert_allclose(rec.time, T, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(rec.displacement, X, rtol=1e-12)


def test_parquet_without_pyarrow_is_a_clear_error(tmp_path, monkeypatch):
    (tmp_path / "r.parquet").write_bytes(b"PAR1")
    (tmp_path / "r.json").write_text(json.dumps(RIG))
    monkeypatch.setitem(sys.modules, "pyarrow", None)
    monkeypatch.setitem(sys.modules, "pyarrow.parquet", None)
    with pytest.raises(InputError, match=r"needs pyarrow.*impactdamper\[parquet\]"):
        load_recording(tmp_path / "r.parquet")


def test_semicolons_with_decimal_commas(tmp_path):
    lines = ["time_s;displacement_mm"] + [f"{float(t)!r};{float(x * 1e3)!r}".replace(".", ",") for t, x in zip(T, X)]
    (tmp_path / "r.csv").write_text("\n".join(lines) + "\n")
    (tmp_path / "r.json").write_text(json.dumps(RIG))
    rec = load_recording(tmp_path / "r.csv")
    np.testing.assert_allclose(rec.time, T, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(rec.displacement, X, rtol=1e-12)
    assert any("decimal commas read as points" in w for w in rec.warnings)


def test_debug_after_the_command_is_explained(capsys):
    from impactdamper.cli.main import main

    with pytest.raises(SystemExit) as e:
        main(["solve", "--d0", "1", "--rm", "0.1", "--chi", "0.8", "--debug"])
    assert e.value.code == 2 and "--debug goes before the command" in capsys.readouterr().err


def test_json_to_a_file_still_prints_the_answer(tmp_path, capsys):
    code, out, err = run(["limit-cycle", f"--json={tmp_path / 'lc.json'}"], capsys)
    assert code == 0 and "wrote" in err
    assert json.loads((tmp_path / "lc.json").read_text())["A1"] > 0
    assert out.strip() and not out.lstrip().startswith("{")  # the human summary, not the JSON
