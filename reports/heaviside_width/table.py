"""The Heaviside-width table of README.md, from the committed summaries.

    python3 reports/heaviside_width/table.py > reports/heaviside_width/table.md

Half width w = 1, 0.5 (numerics.heaviside_half_width), and one w = 2 run at a = 8 with 5120
triangles (mesh level 4 instead of 3): the folders here, each with the
mobility.json that `capsule mobility` wrote (its shell at the run's w). w = 2 (the paper's):
reports/tau_at_v5/ (a = 5, tau = 2) and the members of reports/table1/radius_ca0.05_eb0/
(a = 8, tau = 2, runs.csv), with r_inf of their shells from
reports/normal_mobility/table1_scaling.md (Ca = 0.05, Eb = 0 section).
"""
import csv
import json
import os

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))

# r_inf of the w = 2 shells, (a, V) -> r_inf, from the first table of table1_scaling.md.
R_INF = {}
with open(os.path.join(ROOT, "reports/normal_mobility/table1_scaling.md")) as f:
    for line in f:
        if line.startswith("## ") and R_INF:
            break
        c = [x.strip() for x in line.split("|")[1:-1]]
        if len(c) > 4 and c[1] == "0.0":
            try:
                R_INF[(float(c[2]), float(c[0]))] = float(c[3])
            except ValueError:
                pass

rows = []
for d in sorted(os.listdir(HERE)):
    p = os.path.join(HERE, d)
    if not os.path.isfile(os.path.join(p, "summary.json")):
        continue
    s = json.load(open(os.path.join(p, "summary.json")))
    m = json.load(open(os.path.join(p, "mobility.json")))
    rows.append({
        "a": s["lattice"]["a"], "V": s["scene"]["physics"]["V"],
        "w": s["scene"]["numerics"].get("heaviside_half_width", 2.0),
        "level": s["scene"]["capsule"]["mesh_level"],
        "kts": s["response_fit"]["k_tau"], "ktr": s["recovery_fit"]["k_tau"],
        "D": s["at_stop"]["D_xy"], "r": m["r_inf"], "factor": m["factor"],
    })
for v in ["v5", "v02"]:
    s = json.load(open(os.path.join(ROOT, f"reports/tau_at_v5/{v}_tau2.0/summary.json")))
    a, V = s["lattice"]["a"], s["scene"]["physics"]["V"]
    rows.append({
        "a": a, "V": V, "w": 2.0, "level": 3,
        "kts": s["response_fit"]["k_tau"], "ktr": s["recovery_fit"]["k_tau"],
        "D": s["at_stop"]["D_xy"],
    })
with open(os.path.join(ROOT, "reports/table1/radius_ca0.05_eb0/runs.csv")) as f:
    for m in csv.DictReader(f):
        a, V, eta = float(m["radius"]), float(m["V"]), float(m["eta"])
        if a == 8.0 and eta == 0.0 and V != 1.0:
            rows.append({
                "a": a, "V": V, "w": 2.0, "level": int(m["mesh_level"]),
                "kts": float(m["k_tau_s"]), "ktr": float(m["k_tau_r"]), "D": float(m["D_stop"]),
            })
A_M = {5.0: 4.508, 8.0: 7.508}  # marker radii of the hydrodynamic radius correction
for r in rows:
    if "r" not in r:
        r["r"] = R_INF[(r["a"], r["V"])]
        r["factor"] = r["r"] * r["a"] / A_M[r["a"]]

rows.sort(key=lambda r: (-r["V"], -r["w"], r["a"], r["level"]))
print("| V | w | a | mesh level | kτ_s | kτ_r | D at stop (kt = 8) | r∞ (shell at w) | kτ_r scaled |")
print("|---|---|---|---|---|---|---|---|---|")
for r in rows:
    print(f"| {r['V']} | {r['w']} | {r['a']:g} | {r['level']} | {r['kts']:.4f} | {r['ktr']:.4f} | {r['D']:.4f} "
          f"| {r['r']:.5f} | {r['ktr'] * r['factor']:.4f} |")

print()
print("Change from w = 2 (%, of the w = 2 value), and from a = 5 to 8 at each w:")
print()
print("| V | a | w | kτ_s | kτ_r | D |")
print("|---|---|---|---|---|---|")
by = {(r["V"], r["w"], r["a"]): r for r in rows if r["level"] == 3}
for V in [5.0, 0.2]:
    for a in [5.0, 8.0]:
        base = by[(V, 2.0, a)]
        for w in [1.0, 0.5]:
            r = by.get((V, w, a))
            if r:
                ch = [100 * (r[k] / base[k] - 1) for k in ["kts", "ktr", "D"]]
                print(f"| {V} | {a:g} | 2 → {w} | {ch[0]:+.2f} | {ch[1]:+.2f} | {ch[2]:+.2f} |")
print()
print("| V | w | kτ_s a = 5 → 8 | kτ_r raw a = 5 → 8 | kτ_r scaled a = 5 → 8 | D a = 5 → 8 |")
print("|---|---|---|---|---|---|")
for V in [5.0, 0.2]:
    for w in [2.0, 1.0, 0.5]:
        p, q = by.get((V, w, 5.0)), by.get((V, w, 8.0))
        if p and q:
            ch = lambda k: 100 * (q[k] / p[k] - 1)
            sc = 100 * (q["ktr"] * q["factor"] / (p["ktr"] * p["factor"]) - 1)
            print(f"| {V} | {w} | {ch('kts'):+.2f} | {ch('ktr'):+.2f} | {sc:+.2f} | {ch('D'):+.2f} |")
