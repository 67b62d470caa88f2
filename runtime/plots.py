"""matplotlib figures (Agg backend: files, no screen). Every figure is written atomically."""
from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from .files import write_atomic  # noqa: E402


def save(fig, path):
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    write_atomic(path, buf.getvalue())


def plot_identification(path, t, measured, model, fit):
    fig, ax = plt.subplots(figsize=(8, 3.2))
    ax.plot(t, measured * 1e3, ".", ms=2, color="0.4", label="measured (de-spiked)")
    ax.plot(t, model * 1e3, "-", lw=1.2, color="C3", label="model, restarted every period")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("X (mm)")
    ax.set_title(f"alpha={fit['alpha']:.4g}, beta={fit['beta']:.4g}, gamma={fit['gamma']:.4g}; "
                 f"fit error {fit['methods']['weak_form']['fit_error']:.3f}", fontsize=9)
    ax.legend(fontsize=8, loc="upper right")
    save(fig, path)
