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


def test_every_readme_marker_has_a_registry_entry(rn):
    keys = [m.group(1) for m in rn.MARKER.finditer((ROOT / "README.md").read_text())]
    assert keys and set(keys) <= set(rn.REGISTRY)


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
