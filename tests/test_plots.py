"""Figures: journal sizes and fonts, one legend outside the axes listing only what is drawn, spectra cut
to the decades that matter, the paper's symbols, no paths in titles, png/pdf/svg."""
import numpy as np
import pytest

from impactdamper.runtime import plots
from impactdamper.runtime.params import InputError


@pytest.fixture
def captured(monkeypatch):
    figs = []
    monkeypatch.setattr(plots, "save", lambda fig, path: figs.append((fig, path)))
    yield figs
    import matplotlib.pyplot as plt

    plt.close("all")


def _texts(fig):
    return [t for t in fig.findobj(lambda o: hasattr(o, "get_fontsize") and hasattr(o, "get_text")) if t.get_text()]


def _rows():
    rows = []
    for d0 in (0.5, 1.0, 1.5):
        for chi in (0.8, 0.7):
            rows.append(dict(method="analytic", d0=d0, rm=0.1, chi=chi, start="limit-cycle", status="converged",
                             Ac_over_Au=0.9 - 0.1 * d0, stable=""))
            rows.append(dict(method="numeric", d0=d0, rm=0.1, chi=chi, start="limit-cycle", status="ok",
                             Ac_over_Au=0.85 - 0.1 * d0, stable=""))
            # no 'rest' rows, and every orbit unstable: those two markers never appear
            rows.append(dict(method="orbit", d0=d0, rm=0.1, chi=chi, start="limit-cycle", status="converged",
                             Ac_over_Au=0.8 - 0.1 * d0, stable=False))
    return rows


def test_grid_figure_has_one_outside_legend_of_what_is_drawn(captured):
    plots.ac_grid("x.png", _rows(), (0.8, 0.7), (0.1,))
    fig, _ = captured[0]
    assert fig.get_size_inches()[0] == plots.DOUBLE
    assert len(fig.legends) == 1 and all(ax.get_legend() is None for ax in fig.axes)
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "exact RL orbit, unstable" in labels and "analytical (largest valid root)" in labels
    assert "exact RL orbit, stable" not in labels and "numerical, from rest" not in labels
    fig.canvas.draw()  # the legend sits above every axes
    top = max(ax.get_position().y1 for ax in fig.axes)
    box = fig.legends[0].get_window_extent().transformed(fig.transFigure.inverted())
    assert box.y0 >= top - 1e-6
    texts = " ".join(t.get_text() for t in _texts(fig))
    assert r"$A_c/A_u$" in texts and r"$d_0$" in texts and r"$\chi$" in texts and r"$r_m$" in texts
    assert min(t.get_fontsize() for t in _texts(fig)) >= 7  # readable at print size


def test_spectra_are_cut_below_the_peak(captured):
    t = np.arange(4096) * 0.1
    x = np.sin(0.95 * t) + 1e-3 * np.sin(3 * 0.95 * t)
    f = 2 * np.pi * np.fft.rfftfreq(len(t), 0.1)
    p = np.abs(np.fft.rfft(x)) ** 2 + 1e-30  # numerical floor 30 decades down
    plots.fig9("x.png", [(r"$d_0$ = 1.6", t, x, f, p)])
    fig, _ = captured[0]
    spec = fig.axes[1]
    lo, hi = spec.get_ylim()
    assert lo == pytest.approx(10.0 ** -plots.SPECTRUM_DECADES) and hi <= 10
    assert spec.get_xlim()[1] <= 6.0
    assert fig.get_size_inches()[0] == plots.DOUBLE


def test_formats_and_paths(tmp_path):
    assert plots.figure_path(tmp_path / "a.pdf") == tmp_path / "a.pdf"
    assert plots.figure_path(tmp_path / "a", "svg") == tmp_path / "a.svg"
    assert plots.figure_path(tmp_path / "a") == tmp_path / "a.png"
    with pytest.raises(InputError, match="--format"):
        plots.figure_path(tmp_path / "a.pdf", "svg")
    with pytest.raises(InputError, match="png, pdf, svg"):
        plots.figure_name("a", "tiff")
    heads = {"png": b"\x89PNG", "pdf": b"%PDF", "svg": b"<?xml"}
    for fmt, head in heads.items():
        for k in (1, 2):
            plots.ac_grid(tmp_path / f"g{k}.{fmt}", _rows(), (0.8, 0.7), (0.1,))
        one, two = (tmp_path / f"g{k}.{fmt}").read_bytes(), (tmp_path / f"g{3 - k}.{fmt}").read_bytes()
        assert one.startswith(head)
        if fmt != "pdf":  # matplotlib numbers pdf objects per process; png and svg carry no dates or ids
            assert one == two


def test_cli_rejects_an_unknown_format(capsys):
    from impactdamper.cli.main import main

    with pytest.raises(SystemExit) as e:
        main(["reproduce", "--format", "tiff", "--out", "nowhere"])
    assert e.value.code == 2 and "--format" in capsys.readouterr().err


def test_identify_plot_in_the_format_asked(tmp_path):
    from synthetic import PAPER, simulate_recording, write

    from impactdamper.cli.main import main

    t, X = simulate_recording(8, 256, X_start=PAPER["x0"] * 3.0, noise=2e-5)
    csv = write(tmp_path, "rec", t, X, {"primary_mass_kg": PAPER["M"], "spring_stiffness_N_per_m": PAPER["k"]})
    assert main(["identify", str(csv), "--plot", str(tmp_path / "fit"), "--format", "pdf", "--json=" + str(tmp_path / "o.json")]) == 0
    assert (tmp_path / "fit.pdf").read_bytes().startswith(b"%PDF")
    assert main(["identify", str(csv), "--plot", str(tmp_path / "fit.svg"), "--format", "pdf"]) == 2  # suffix disagrees
