"""Detection rate of runtime/impacts.detect_impacts against noise level and jump size.

    python benchmarks/impact_detection.py [--out docs/impact_detection.png] [--seconds 4]

The motion is the model's own flight, written here independently of runtime/: a harmonic
oscillation (the paper rig's omega, amplitude A) whose velocity jumps by dv at impacts spaced about
a third of a period apart (random), like a damper's 2-4 impacts per cycle. The jump size is given in
units of the sensitivity sigma_x sqrt(12 / N^3) / dt, N the mean number of samples between impacts.
Noise: white, or band-limited (white through a 2nd-order low-pass at a tenth of the sampling rate),
at 0.1, 0.3 and 1 % of A. A jump counts as found when an impact is reported within 3 samples.
Also reported: false detections per second on the same motion without jumps.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
from scipy.signal import butter, lfilter

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from synthetic import jumping_flight  # noqa: E402  (the test-only motion, written apart from runtime/)

from impactdamper.runtime.impacts import detect_impacts
from impactdamper.runtime.noise import estimate_noise

OMEGA, A, FS = 36.9, 0.02, 2000.0


def noise(n, sigma, kind, rng):
    e = rng.standard_normal(n)
    if kind == "band-limited":
        b, a = butter(2, 0.2)
        e = lfilter(b, a, e)
    return sigma * e / e.std()


def run(seconds=4.0, seed=1):
    rng = np.random.default_rng(seed)
    period = 2 * math.pi / OMEGA
    n_gap = 0.35 * period * FS  # mean samples between impacts
    rows = []
    for kind in ("white", "band-limited"):
        for level in (0.001, 0.003, 0.01):
            sigma = level * A
            unit = sigma * math.sqrt(12 / n_gap**3) * FS  # sigma_x sqrt(12/N^3) / dt
            t, x, _ = jumping_flight(seconds, 0.0, rng, OMEGA, A, FS)
            xn = x + noise(len(x), sigma, kind, rng)
            false_peaks, _, _ = detect_impacts(t, xn, period, estimate_noise(xn, period, 1 / FS))
            for mult in (8, 16, 32, 64, 128, 256):
                t, x, jumps = jumping_flight(seconds, mult * unit, rng, OMEGA, A, FS)
                xn = x + noise(len(x), sigma, kind, rng)
                peaks, _, _ = detect_impacts(t, xn, period, estimate_noise(xn, period, 1 / FS, kinks=True))
                found = sum(bool(len(peaks)) and np.min(np.abs(peaks - j)) <= 3 for j in jumps)
                rows.append(dict(kind=kind, level=level, mult=mult, dv=mult * unit, rate=found / len(jumps),
                                 false_per_s=len(false_peaks) / seconds))
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/impact_detection.png")
    ap.add_argument("--seconds", type=float, default=4.0)
    a = ap.parse_args(argv)
    rows = run(a.seconds)
    print("| noise | level | jump / (sigma sqrt(12/N^3)/dt) | jump (m/s) | detected | false per s (no jumps) |")
    print("| --- | --- | --- | --- | --- | --- |")
    for r in rows:
        print(f"| {r['kind']} | {r['level'] * 100:g} % | {r['mult']} | {r['dv']:.3g} | {r['rate'] * 100:.0f} % | "
              f"{r['false_per_s']:.2f} |")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(8, 3.2), sharey=True)
    for ax, kind in zip(axes, ("white", "band-limited")):
        for level in (0.001, 0.003, 0.01):
            rs = [r for r in rows if r["kind"] == kind and r["level"] == level]
            ax.semilogx([r["mult"] for r in rs], [100 * r["rate"] for r in rs], "o-", label=f"{level * 100:g} % of A")
        ax.set_title(f"{kind} noise", fontsize=9)
        ax.set_xlabel("velocity jump / (sigma_x sqrt(12/N^3) / dt)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("impacts detected (%)")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(a.out, dpi=150)
    print(f"wrote {a.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
