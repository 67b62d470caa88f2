"""Is a blind recording's `friction_higher_order` visible against the best cubic friction a refit reaches?

    python tests/blind_friction_premise.py DIR [DIR ...] --out docs/blind_friction_premise.json [--jobs 2]

diagnose refits alpha, beta, gamma and the static offset (the sheet's are off by up to 10 %), and a refitted
cubic absorbs whatever part of an added friction shape is cubic over the slips the motion visits. The
catalogue (tests/blind_catalogue.py) therefore judges this label visible against that cubic
(blind_catalogue.best_cubic: the least-squares cubic of the true friction over the recording's slips, exact
sums) with `visibility(..., reference=...)`, whose static offset counts as fitted (the short-span difference
has its mean taken out, the mean's shift is not counted). This script checks that from outside the draw:
each friction_higher_order seed found in the folders' truth files is generated again (same bits: a
recording depends on its seed only; `same_draw_as_folder` says whether the folder holds that draw), its
final draw captured through generate's runs hook, the best cubic fitted again and the visibility taken
again against it (the generator also asks the draw to be visible against the effect-free system, the
truth's own cubic: `visible_against_effect_off`, from the truth file). A recording not visible against it cannot be told from a clean recording of that cubic
by any method that refits the cubic.

History: until 2026-12-23 the label added a Stribeck/Gauss/rational/tanh shape less its Taylor cubic at V0
(widths 0.5-1 V0, smooth over the slips visited) and was judged against the truth's cubic; measured here
then, only 2 of the 12 recordings of halves 2016-2140 and 3907-4031 were visible against the best cubic.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import blind_catalogue as bc  # noqa: E402
from blind_catalogue import best_cubic  # noqa: E402,F401  (tests import it from here too)
from blind_sim import Diverged, Sticks  # noqa: E402


def measure(seed, folder_truth=None):
    """One seed's row: its recording generated again, the final draw captured (generate's runs hook), and
    the catalogue's visibility (blind_catalogue.visibility with reference = the best cubic) taken again.
    folder_truth: the truth file the seed was found in; whether it is the recording generated now."""
    run = {}
    _, truth, *_ = bc.generate(seed, runs=run)  # the final draw's system, motion and start
    sys_on, on, st_on, t_pre = run["sys_on"], run["on"], run["st_on"], run["t_pre"]
    level = bc.plan(seed)[0]
    n = int(round(bc.DURATION * bc.FS))
    cubic, beyond, added = best_cubic(sys_on, on, n)
    try:
        st_c = bc._stats(bc._run(cubic, run["y0"], t_pre, n, no_stick=False), t_pre, n)
        v = bc.visibility(sys_on, None, on, st_on, None, t_pre, "friction_higher_order", True, level,
                          reference=(cubic, st_c))
        vb = {"short": v["short_rms_over_noise_sigma"], "amplitude": v["amplitude_change"],
              "mean": v["mean_shift_over_amplitude"], "rate": v["impact_rate_change"]}
        visible = v["visible"]
    except (Sticks, Diverged):
        vb, visible = dict.fromkeys(("short", "amplitude", "mean", "rate"), float("nan")), False
    v0 = truth.get("visibility_effect_off", truth["visibility"])  # recordings drawn before 2026-12-23: one only
    return {"id": truth["id"], "seed": seed, "level": level, "sensor": truth["sensor"],
            "form": truth["true"]["friction_extra"]["form"], "strength": truth["strength"],
            "attempts": truth["attempts"],
            "added_rms_over_F0": added / sys_on.F0, "beyond_best_cubic_rms_over_F0": beyond / sys_on.F0,
            "best_cubic_over_truth": {k: getattr(cubic, k) / getattr(sys_on, k) for k in ("F0", "F1", "F2", "F3")},
            "against_effect_off": {"short": v0["short_rms_over_noise_sigma"], "amplitude": v0["amplitude_change"],
                                   "mean": v0["mean_shift_over_amplitude"], "rate": v0["impact_rate_change"]},
            "against_best_cubic": vb, "visible_against_best_cubic": bool(visible),
            "visible_against_effect_off": bool(v0["visible"]),
            "generator_judged_visible_against_best_cubic": truth["visibility"].get("against") is not None
            and truth["visibility"]["visible"],
            "same_draw_as_folder": None if folder_truth is None else
            json.loads(Path(folder_truth).read_text())["true"] == json.loads(json.dumps(truth["true"]))}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folders", nargs="+", type=Path, help="catalogue folders (their truth/ files name the seeds)")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--jobs", type=int, default=1)
    a = ap.parse_args(argv)
    found = sorted((json.loads(f.read_text())["seed"], str(f)) for d in a.folders for f in (d / "truth").glob("*.json")
                   if json.loads(f.read_text())["label"] == "friction_higher_order")
    if not found:
        raise SystemExit("error: no friction_higher_order recording in " + ", ".join(map(str, a.folders)))
    if a.jobs > 1:
        from multiprocessing import Pool
        with Pool(a.jobs) as pool:
            rows = pool.starmap(measure, found, chunksize=1)
    else:
        rows = [measure(*sf) for sf in found]
    stale = [r["id"] for r in rows if not r["same_draw_as_folder"]]
    if stale:
        print("warning: these folders' recordings are not what the generator draws now (measured: the new "
              "draws): " + ", ".join(stale), file=sys.stderr)
    visible = [r["id"] for r in rows if r["visible_against_best_cubic"]]
    out = {"command": "python tests/blind_friction_premise.py " + " ".join(map(str, a.folders)) + f" --out {a.out}",
           "n": len(rows), "visible_against_best_cubic": len(visible), "visible_ids": visible,
           "visible_against_both": sum(r["visible_against_best_cubic"] and r["visible_against_effect_off"] for r in rows),
           "not_the_folders_draw": stale,
           "thresholds": {"short": bc.VIS_SHORT, "amplitude": bc.VIS_AMPLITUDE, "mean": bc.VIS_MEAN,
                          "rate": bc.VIS_RATE}, "rows": rows}
    a.out.write_text(json.dumps(out, indent=1) + "\n")
    print(f"{len(visible)} of {len(rows)} friction_higher_order recordings visible against the best cubic: "
          + (", ".join(visible) or "none"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
