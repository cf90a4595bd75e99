#!/usr/bin/env python3
"""The active-set threshold on a vesicle: for each active_set_fraction given, one
`declash vesicle` run with a preset that sets it, and from the report's iteration_log the
active-set and full steps and their median ms (docs/benchmarks.md "Active-set iterations").

usage: bench/active_set_sweep.py DECLASH ATOMS FRACTION...   (ATOMS 1000000: the default vesicle)
"""
import json
import os
import statistics
import subprocess
import sys
import tempfile


def main():
    if len(sys.argv) < 4:
        sys.exit(__doc__)
    declash, atoms, fractions = sys.argv[1], sys.argv[2], [float(f) for f in sys.argv[3:]]
    with tempfile.TemporaryDirectory() as tmp:
        preset = os.path.join(tmp, "p.json")
        subprocess.run([declash, "vesicle", "--plan-only", "-q", "--atoms", atoms, "--save-preset", preset],
                       check=True, stdout=subprocess.DEVNULL)
        settings = json.load(open(preset))
        print("fraction iterations solve_s active_steps active_median_ms full_steps "
              "late_full_median_ms pose_trials_ms_per_it solver_bytes_per_atom")
        for f in fractions:
            settings["active_set_fraction"] = f
            json.dump(settings, open(preset, "w"))
            report = os.path.join(tmp, "r.json")
            subprocess.run([declash, "vesicle", "--atoms", atoms, "--preset", preset, "-o",
                            os.path.join(tmp, "v.cif"), "--report", report, "--overwrite", "-q"], check=True)
            r = json.load(open(report))
            n, log = r["atoms"], r["iteration_log"]
            active = [e["ms"] for e in log if e["active_atoms"] < n]
            full = [e["ms"] for e in log if e["active_atoms"] == n]
            late = [e["ms"] for e in log if e["active_atoms"] == n and e["colliding"] < 0.01 * r["molecules"]]
            med = lambda v: round(statistics.median(v), 1) if v else "-"
            print(f, r["iterations"], round(r["seconds"], 2), len(active), med(active), len(full),
                  med(late), round(r["stage_ms"]["pose_trials"], 1),
                  round(r.get("solver_bytes_per_atom", 0)), flush=True)


if __name__ == "__main__":
    main()
