"""The ghost-rate comparison table of README.md, from the committed summaries.

    python3 reports/ghost_rates/table.py > reports/ghost_rates/table.md

Paper rates (fixed s_q = 1.2, s_m = 1.98): reports/tau_at_v5/ (a = 5) and the a = 8 members of
reports/table1/radius_ca0.05_eb0/ (tau = 2, from its runs.csv) and a8_v5_tau1.0_paper here.
Following rates (numerics.ghost_rates = "follow"): the folders here.
"""
import csv
import json
import math
import os

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))


def summary(path):
    s = json.load(open(os.path.join(path, "summary.json")))
    return {
        "a": s["lattice"]["a"],
        "V": s["scene"]["physics"]["V"],
        "tau": s["lattice"]["tau_outer"],
        "tau_in": s["lattice"]["tau_inner"],
        "kts": s["response_fit"]["k_tau"],
        "ktr": s["recovery_fit"]["k_tau"],
        "D": s["at_stop"]["D_xy"],
        "theta": s["at_stop"]["theta"] / math.pi,
        "steps": s["cost"]["steps"],
    }


rows = {}
for d in sorted(os.listdir(os.path.join(ROOT, "reports/tau_at_v5"))):
    p = os.path.join(ROOT, "reports/tau_at_v5", d)
    if os.path.isfile(os.path.join(p, "summary.json")):
        r = summary(p)
        rows[(r["a"], r["V"], r["tau"], "paper")] = r
for d in sorted(os.listdir(HERE)):
    p = os.path.join(HERE, d)
    if os.path.isfile(os.path.join(p, "summary.json")):
        r = summary(p)
        kind = "paper" if d.endswith("_paper") else "follow"
        rows[(r["a"], r["V"], r["tau"], kind)] = r
with open(os.path.join(ROOT, "reports/table1/radius_ca0.05_eb0/runs.csv")) as f:
    for m in csv.DictReader(f):
        if float(m["radius"]) == 8.0 and float(m["eta"]) == 0.0:
            v = float(m["V"])
            rows[(8.0, v, 2.0, "paper")] = {
                "a": 8.0, "V": v, "tau": 2.0, "tau_in": v * 1.5 + 0.5,
                "kts": float(m["k_tau_s"]), "ktr": float(m["k_tau_r"]),
                "D": float(m["D_stop"]), "theta": float("nan"), "steps": None,
            }

print("| a | V | τ (τ_in) | rates | Λ_q inside | kτ_s | kτ_r | D at stop (kt = 8) | θ/π at stop |")
print("|---|---|---|---|---|---|---|---|---|")
for key in sorted(rows, key=lambda k: (k[0], -k[1], k[2], k[3] != "paper")):
    r = rows[key]
    lam_out = (r["tau"] - 0.5) * (1 / 1.2 - 0.5)
    lam_in = lam_out if key[3] == "follow" else (r["tau_in"] - 0.5) * (1 / 1.2 - 0.5)
    th = "" if math.isnan(r["theta"]) else "%.4f" % r["theta"]
    print("| %g | %g | %g (%g) | %s | %.3f | %.4f | %.4f | %.4f | %s |" % (
        r["a"], r["V"], r["tau"], r["tau_in"], key[3], lam_in, r["kts"], r["ktr"], r["D"], th))

print()
print("Change from the smallest to the largest τ (%, of the smallest τ's value), per a, V and rates:")
print()
print("| a | V | rates | τ | kτ_s | kτ_r | D |")
print("|---|---|---|---|---|---|---|")
groups = {}
for (a, v, tau, kind), r in rows.items():
    groups.setdefault((a, v, kind), []).append(r)
for (a, v, kind), rs in sorted(groups.items(), key=lambda g: (g[0][0], -g[0][1], g[0][2])):
    if len(rs) < 2:
        continue
    rs.sort(key=lambda r: r["tau"])
    lo, hi = rs[0], rs[-1]
    pct = lambda q: 100 * (hi[q] - lo[q]) / lo[q]
    print("| %g | %g | %s | %g → %g | %+.2f | %+.2f | %+.2f |" % (
        a, v, kind, lo["tau"], hi["tau"], pct("kts"), pct("ktr"), pct("D")))
