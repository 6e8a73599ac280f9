#!/usr/bin/env python3
"""The capsules' time scales beside the normal mobility of their marker shells.

Usage (from the repository root):

    python3 reports/normal_mobility/scaling.py > reports/normal_mobility/scaling.md

Reads `reports/normal_mobility/normal_mobility.json` (the `capsules` list: r_inf of each
capsule run's marker shell, `capsule report normal_mobility --tier full`) and the
`summary.json` of every run in `reports/recovery_stages/` and
`reports/paper_base/`. For each run it prints kτ_s, kτ_r and the same scaled by the model

    kτ (continuum, target radius a) = kτ (lattice) · r_inf(a_m) · a / a_m

in which the shape of a shell of marker radius a_m moves r_inf times as fast as a continuum
shell's (the normal mobility's deficit) and a continuum capsule of radius a_m with the
scene's shear modulus (set from Ca at the target radius a) relaxes a_m/a times as fast as
one of radius a. a_m = a without the radius correction and a - 0.492 with it. If the model
holds, the scaled values do not depend on a; nothing of the capsules' answers enters r_inf.
"""
import glob
import json
import os
import sys

ROOT = sys.argv[1] if len(sys.argv) > 1 else "."
# δ of the radius correction by kernel (src/ibm/hydrodynamic.rs)
OFFSET = {"cosine": 0.492, "peskin4": 0.492, "roma3": 0.390}


def mobility():
    with open(os.path.join(ROOT, "reports/normal_mobility/normal_mobility.json")) as f:
        d = json.load(f)
    return {(i["shell"].get("kernel", "Cosine").lower(), round(i["shell"]["a"], 6), i["shell"]["level"]):
            i["compliance"] for i in d["capsules"]}


def runs():
    pats = ["reports/recovery_stages/*/summary.json", "reports/paper_base/*/summary.json"]
    for pat in pats:
        for p in sorted(glob.glob(os.path.join(ROOT, pat))):
            s = json.load(open(p))
            sc = s["scene"]
            num = sc["numerics"]
            fits = (s.get("response_fit") or {}, s.get("recovery_fit") or {})
            if any("k_tau" not in f for f in fits):
                continue  # a run without both fits (a short probe)
            yield os.path.relpath(os.path.dirname(p), ROOT), s


def main():
    r_of = mobility()
    rows = []
    for name, s in runs():
        sc = s["scene"]
        a = sc["capsule"]["radius"]
        level = sc["capsule"]["mesh_level"]
        corr = sc["numerics"].get("radius_correction", "none")
        kernel = sc["numerics"].get("kernel", "cosine")
        am = a - (OFFSET[kernel] if corr == "hydrodynamic" else 0.0)
        r = r_of.get((kernel, round(am, 6), level))
        if r is None:
            continue
        ca = sc["physics"]["Ca"]
        series = (name.split("/")[1].split("_")[0] if "paper_base" in name else "recovery_stages",
                  ca, kernel, corr, level, sc["numerics"].get("tau"))
        kts = s["response_fit"]["k_tau"]
        ktr = s["recovery_fit"]["k_tau"]
        f = r * a / am
        rows.append((series, a, name, r, kts, ktr, kts * f, ktr * f, s["at_stop"]["D_xy"]))
    print("# The capsules' time scales scaled by their shells' normal mobility\n")
    print("`python3 reports/normal_mobility/scaling.py` (see its docstring for the model).\n")
    groups = {}
    for row in rows:
        key = ("paper_base" if "paper_base" in row[2] else "recovery_stages",) + row[0][1:]
        groups.setdefault(key, []).append(row)
    for key in sorted(groups, key=str):
        src, ca, kernel, corr, level, tau = key
        print(f"## {src}: Ca = {ca}, kernel {kernel}, radius correction {corr}, mesh level {level}, τ = {tau}\n")
        print("| run | a | r_inf(a_m) | D at stop | kτ_s | kτ_r | kτ_s · r a/a_m | kτ_r · r a/a_m |")
        print("|---|---|---|---|---|---|---|---|")
        g = sorted(groups[key], key=lambda x: x[1])
        for (_, a, name, r, kts, ktr, skts, sktr, d) in g:
            print(f"| {name} | {a} | {r:.5} | {d:.4f} | {kts:.4f} | {ktr:.4f} | {skts:.4f} | {sktr:.4f} |")
        if len(g) > 1:
            def spread(i, rows):
                v = [x[i] for x in rows]
                return (max(v) - min(v)) / (sum(v) / len(v))
            print(f"\nspread (max - min over mean): kτ_s {spread(4, g):.1%} raw, {spread(6, g):.1%} scaled; "
                  f"kτ_r {spread(5, g):.1%} raw, {spread(7, g):.1%} scaled")
            g5 = [x for x in g if x[1] >= 5]
            if len(g5) > 1 and len(g5) < len(g):
                print(f"over a >= 5: kτ_s {spread(4, g5):.1%} raw, {spread(6, g5):.1%} scaled; "
                      f"kτ_r {spread(5, g5):.1%} raw, {spread(7, g5):.1%} scaled")
            print()
        else:
            print()


main()
