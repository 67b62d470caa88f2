"""The shipped recordings are found through the installed package, from any working directory, with no path
outside the repository (issue 12, item 1)."""
import glob
import json
import os
import subprocess
import sys
from pathlib import Path


REPO = Path(__file__).resolve().parents[1]
PROBE = ("import json, impactdamper; from impactdamper.runtime.paths import stickslip_data; p = stickslip_data(); "
         "print(json.dumps({'pkg': impactdamper.__file__, 'data': str(p), "
         "'files': sorted(f.name for f in p.iterdir())}))")
EXPECTED = {"k168Nm_v4300.mat", "k168Nm_v42.mat", "k168Nm_v1100.mat", "k1002Nm_v4300.mat",
            "LICENCE-CeCILL-B.txt", "README.md"}


def _probe(cwd, env_extra=None):
    env = {k: v for k, v in os.environ.items() if k != "IMPACTDAMPER_DATA"}
    env.update(env_extra or {})
    out = subprocess.run([sys.executable, "-c", PROBE], cwd=cwd, env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout)


def test_data_found_from_another_directory(tmp_path):
    got = _probe(tmp_path)
    assert EXPECTED <= set(got["files"])
    assert Path(got["data"]).is_relative_to(Path(got["pkg"]).parent)


def test_impactdamper_data_overrides(tmp_path):
    (tmp_path / "mine").mkdir()
    got = _probe(tmp_path, {"IMPACTDAMPER_DATA": str(tmp_path / "mine")})
    assert got["data"] == str(tmp_path / "mine") and got["files"] == []


def test_wheel_ships_the_data(tmp_path):
    """A non-editable install (the wheel pip builds) carries data/stickslip and finds it inside site-packages."""
    wheel_dir, site = tmp_path / "wheel", tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(wheel_dir), str(REPO)],
                   check=True, capture_output=True)
    whl = glob.glob(str(wheel_dir / "*.whl"))
    assert len(whl) == 1
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(site), whl[0]],
                   check=True, capture_output=True)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    got = _probe(elsewhere, {"PYTHONPATH": str(site)})
    assert Path(got["pkg"]).is_relative_to(site), got["pkg"]
    assert Path(got["data"]).is_relative_to(site)
    assert EXPECTED <= set(got["files"])


def test_no_absolute_paths_in_sources():
    bad = []
    for f in list(REPO.glob("runtime/*.py")) + list(REPO.glob("cli/*.py")) + [REPO / "Makefile", REPO / "README.md"]:
        text = f.read_text()
        for needle in ("/work/", "../shared"):
            if needle in text:
                bad.append(f"{f.name}: {needle}")
    assert not bad, bad
