"""`reproduce --quick` writes a complete report: every section, every figure, the data behind each."""
import csv

import pytest

from impactdamper.cli.main import main


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduction")
    assert main(["reproduce", "--quick", "--out", str(out)]) == 0
    return out


def test_report_has_every_section_and_its_figures(report):
    text = (report / "report.md").read_text()
    for heading in ("Table 1", "Fig. 9", "Figs. 10-11", "two impacts per cycle", "conclusions, checked",
                    "Sensitivity to chi", "Identifying friction"):
        assert heading in text, heading
    for png in ("fig5_6_uncontrolled.png", "fig9_controlled.png", "fig10_11_ac_au.png", "chi_sensitivity.png"):
        assert (report / png).stat().st_size > 10_000
        assert f"({png})" in text
    # every conclusion has a verdict
    verdicts = [line for line in text.splitlines() if line.startswith("| ") and line.rstrip().endswith("** |")]
    assert len(verdicts) >= 10
    # the real-data section runs on the recordings shipped in data/stickslip, attribution kept
    assert "Real data: `k168Nm_v4300.mat`" in text and "CeCILL-B" in text
    assert (report / "identify_k168Nm_v4300.png").stat().st_size > 10_000


def test_grid_csv_has_a_row_per_case_and_method(report):
    rows = list(csv.DictReader((report / "fig10_11_grid.csv").open()))
    n_d0 = 12  # quick grid: 0.2..2.4 step 0.2
    counts = {m: sum(r["method"] == m for r in rows) for m in ("analytic", "numeric", "orbit")}
    assert counts == {"analytic": n_d0 * 16, "numeric": 2 * n_d0 * 16, "orbit": n_d0 * 16}
    assert all(r["status"] for r in rows)
    float(rows[0]["d0_nondim"])  # plain numbers, not numpy reprs


def test_table1_matches_eq11(report):
    rows = {r["quantity"]: r for r in csv.DictReader((report / "table1.csv").open())}
    pp = float(rows["peak-to-peak displacement (mm)"]["ours"])
    assert pp == pytest.approx(49.237, rel=2e-3)  # 2 A1 x0 from eq. (11) with the eq. (12) values


def test_bifurcation_section_names_what_the_motion_is_at_the_fig9_points(report):
    text = (report / "report.md").read_text()
    assert "Bifurcation diagrams" in text and (report / "bifurcation_chi_0.8.png").stat().st_size > 10_000
    rows = [line for line in text.splitlines() if line.startswith("| 0.08 | 1.6 |") or line.startswith("| 0.15 | 0.4 |")]
    assert len(rows) == 4  # both Fig. 9 points, both starts
    assert all(("periodic" in r or "chaotic" in r or "quasi-periodic" in r) and "(" in r for r in rows)
    assert "irregular" not in text
