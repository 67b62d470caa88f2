"""scripts/readme_numbers.py: markers filled from commands' --json output; every marker registered."""
import importlib.util
import math
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def rn():
    spec = importlib.util.spec_from_file_location("readme_numbers", ROOT / "scripts" / "readme_numbers.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look their module up there
    spec.loader.exec_module(mod)
    return mod


def _readme_keys(rn):
    return {m.group(1) for m in rn.MARKER.finditer((ROOT / "README.md").read_text())}


def test_every_readme_marker_has_a_registry_entry(rn):
    keys = _readme_keys(rn)
    assert keys, "no markers in README.md"
    assert not keys - set(rn.REGISTRY), f"markers without a registry entry: {sorted(keys - set(rn.REGISTRY))}"


def test_every_registry_entry_has_a_readme_marker(rn):
    # a registered number the README no longer shows is a command `make readme` runs for nothing
    unused = set(rn.REGISTRY) - _readme_keys(rn)
    assert not unused, f"registry entries without a marker in README.md: {sorted(unused)}"


def test_no_number_is_read_from_a_missing_source(rn):
    # every path is a tuple of keys or a function of the command's JSON, every format a str.format
    for key, e in rn.REGISTRY.items():
        assert callable(e.path) or (isinstance(e.path, tuple) and e.path), key
        assert e.source[0] in ("cli", "pytest", "machine", "file", "report"), key
        assert "{" in e.fmt, key


def test_derived_values(rn):
    # a rotation by 0.1 rad scaled by 0.9 next to a real 1.5: one conjugate pair, written once
    z = 0.9 * complex(math.cos(0.1), math.sin(0.1))
    mults = [[1.5, 0.0], [z.real, z.imag], [z.real, -z.imag]]
    assert rn.multipliers_text(mults) == f"1.500, {z.real:.3f} +- {z.imag:.3f}i"
    assert rn.largest_modulus({"multipliers": mults}) == 1.5
    assert rn.modulus(1)({"multipliers": mults}) == pytest.approx(0.9)
    # eq. (11) with alpha = -0.04, gamma = 0.0088: A1 = sqrt(4 * 0.04 / (3 * 0.0088))
    a1 = math.sqrt(4 * 0.04 / (3 * 0.0088))
    branch = {"params": {"alpha": -0.04, "gamma": 0.0088},
              "special_points": [{"kind": "fold", "p": 2.0, "a": a1 / 2}, {"kind": "fold", "p": 1.5, "a": a1}]}
    assert rn.special_ratio("fold")(branch) == pytest.approx(0.5)
    assert rn.special_p("fold", 1)(branch) == 1.5
    assert rn.folds_text(branch) == "2.0000000, 1.5000000"
    rows = {"orbits": [{"d0": 0.5, "converged": True}, {"d0": 0.6, "converged": True},
                       {"d0": 0.7, "converged": False}, {"d0": 0.8, "converged": False}]}
    assert (rn.lost_between(0)(rows), rn.lost_between(1)(rows)) == (0.6, 0.7)


def test_markers_are_filled_from_a_command(rn, monkeypatch, tmp_path):
    # eq. (11): A1 = sqrt(-4 alpha / (3 gamma)) with the paper's alpha = -0.04, gamma = 0.0088
    monkeypatch.setitem(rn.REGISTRY, "a1", rn.Entry(("cli", "limit-cycle"), ("A1",), "{:.4f}"))
    readme = tmp_path / "R.md"
    readme.write_text("A1 is <!--n:a1-->old<!--/n--> x0; untouched <!--n:machine-->m<!--/n-->.\n")
    assert rn.main([str(readme), "--only", "a1"]) == 0
    assert readme.read_text() == f"A1 is <!--n:a1-->{math.sqrt(4 * 0.04 / (3 * 0.0088)):.4f}<!--/n--> x0; untouched " \
                                 "<!--n:machine-->m<!--/n-->.\n"
    readme.write_text("<!--n:nosuchkey-->1<!--/n-->")
    assert rn.main([str(readme)]) == 2


def test_a_reports_summary_table_is_read(rn, tmp_path):
    # blind_evaluate's report layout: the first table with a "named right" column, up to its "all" row
    p = tmp_path / "r.md"
    p.write_text("# t\n\n| noise | n | named right | fraction | false alarms | misses | failed |\n| --- | --- | --- | --- "
                 "| --- | --- | --- |\n| 0.1 % | 21 | 16 | 76 % | 1 | 4 | 0 |\n| all | 21 | 16 | 76 % | 1 | 4 | 0 |\n\n"
                 "| noise | misses | x |\n| all | 9 | 9 |\n")
    s = rn.read_report(p)["summary"]
    assert s["0.1 %"] == {"n": 21, "right": 16, "false_alarms": 1, "misses": 4, "failed": 0} and set(s) == {"0.1 %", "all"}
