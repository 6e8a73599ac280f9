#!/usr/bin/env python3
"""The Table 1 ensembles' time scales beside their shells' normal mobility, at V = 0.2, 1, 5.

Usage (from the repository root):

    python3 reports/normal_mobility/table1_scaling.py > reports/normal_mobility/table1_scaling.md

Reads the `ratios` list of `reports/normal_mobility/normal_mobility.json` (r_inf of the marker
shells of the Table 1 runs, cosine kernel, radius correction, at the runs' tau = 2 and
viscosity ratio V, against the clean interface's m_2(V); `capsule report normal_mobility
--tier full`) and the `runs.csv` of `reports/table1/radius_*` (a = 5 and 8, 1280 triangles)
and `reports/table1/a12.5_one_v_*` (a = 12.5, 5120 triangles; the members finished so far
where the ensemble has no runs.csv yet). Each member's kt_s and kt_r
are scaled as in `scaling.py`, kt * r_inf(a_m) * a / a_m, a_m = a - 0.492. If the model holds
for a kind of scene, the scaled values do not depend on a. The spread is max - min over the
mean, over the radii the member was run at.
"""
import csv
import glob
import json
import os
import sys

ROOT = sys.argv[1] if len(sys.argv) > 1 else "."
OFFSET = 0.492  # the cosine kernel's drag offset (src/ibm/hydrodynamic.rs)
ENSEMBLES = [
    ("Ca = 0.05, Eb = 0", ["radius_ca0.05_eb0", "a12.5_one_v_ca0.05_eb0"]),
    ("Ca = 0.05, Eb = 0.025", ["radius_ca0.05_eb0.025", "a12.5_one_v_ca0.05_eb0.025"]),
    ("Ca = 0.2, Eb = 0", ["radius_ca0.2_eb0"]),
]


def mobility():
    with open(os.path.join(ROOT, "reports/normal_mobility/normal_mobility.json")) as f:
        d = json.load(f)
    return {(round(i["shell"]["a"], 3), i["shell"]["viscosity_ratio"]): i["compliance"]
            for i in d["ratios"] if i["load"] == "Normal"}


def members(folder):
    """(a, V, eta, k tau_s, k tau_r) of each finished member: from the ensemble's runs.csv, or,
    for an ensemble still being built (no runs.csv yet), from its members' summary.json."""
    base = os.path.join(ROOT, "reports/table1", folder)
    path = os.path.join(base, "runs.csv")
    if os.path.exists(path):
        for row in csv.DictReader(open(path)):
            if row["label"].startswith("twin") or row["error"]:
                continue
            yield (float(row["radius"]), float(row["V"]), float(row["eta"]),
                   float(row["k_tau_s"]), float(row["k_tau_r"]))
        return
    for p in sorted(glob.glob(os.path.join(base, "runs/*/summary.json"))):
        s = json.load(open(p))
        sc = s["scene"]
        yield (sc["capsule"]["radius"], sc["physics"]["V"], sc["physics"]["eta"],
               s["response_fit"]["k_tau"], s["recovery_fit"]["k_tau"])


def spread(v):
    return (max(v) - min(v)) / (sum(v) / len(v)) * 100


def main():
    r_of = mobility()
    print("# Table 1's members scaled by their shells' normal mobility\n")
    print("`python3 reports/normal_mobility/table1_scaling.py` (see its docstring for the model).\n")
    for title, folders in ENSEMBLES:
        table = {}
        for folder in folders:
            for a, v, eta, kts, ktr in members(folder):
                am = round(a - OFFSET, 3)
                r = r_of[(am, v)]
                f = r * a / am
                table.setdefault((v, eta), []).append((a, r, kts, ktr, f))
        print(f"## {title}\n")
        print("| V | η | a | r_inf(a_m, V) | kτ_s | kτ_r | kτ_s scaled | kτ_r scaled | spread kτ_r raw → scaled | spread kτ_s raw → scaled |")
        print("|---|---|---|---|---|---|---|---|---|---|")
        for (v, eta) in sorted(table):
            rows = sorted(table[(v, eta)])
            tr = [x[3] for x in rows]
            trs = [x[3] * x[4] for x in rows]
            ts = [x[2] for x in rows]
            tss = [x[2] * x[4] for x in rows]
            for k, (a, r, kts, ktr, f) in enumerate(rows):
                tail = (f"{spread(tr):.1f} % → {spread(trs):.1f} % | {spread(ts):.1f} % → {spread(tss):.1f} %"
                        if k == 0 else " | ")
                print(f"| {v} | {eta} | {a} | {r:.5f} | {kts:.4f} | {ktr:.4f} | {kts * f:.4f} | {ktr * f:.4f} | {tail} |")
        print()


if __name__ == "__main__":
    main()
