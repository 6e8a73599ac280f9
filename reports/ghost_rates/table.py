"""The ghost-rate comparison table of README.md, from the committed summaries.

    python3 reports/ghost_rates/table.py > reports/ghost_rates/table.md

Paper rates (fixed s_q = 1.2, s_m = 1.98): reports/tau_at_v5/ (a = 5), the members of
reports/table1/radius_ca0.05_eb0/ (tau = 2, from its runs.csv: a = 8 at eta = 0, a = 5 at
V = 5, eta = 5 and 10) and a8_v5_tau1.0_paper here. Following rates
(numerics.ghost_rates = "follow", Lambda held at numerics.ghost_rates_tau, default tau): the
other folders here.
"""
import csv
import json
import math
import os

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
LQ = 1 / 1.2 - 0.5  # (1/s_q - 1/2) of the paper's s_q


def summary(path):
    s = json.load(open(os.path.join(path, "summary.json")))
    n = s["scene"]["numerics"]
    kind = n.get("ghost_rates", "paper")
    tau = s["lattice"]["tau_outer"]
    return {
        "a": s["lattice"]["a"],
        "V": s["scene"]["physics"]["V"],
        "eta": s["scene"]["physics"]["eta"],
        "tau": tau,
        "tau_in": s["lattice"]["tau_inner"],
        "kind": kind,
        "held": n.get("ghost_rates_tau", tau) if kind == "follow" else None,
        "kts": s["response_fit"]["k_tau"],
        "ktr": s["recovery_fit"]["k_tau"],
        "D": s["at_stop"]["D_xy"],
        "theta": s["at_stop"]["theta"] / math.pi,
    }


rows = []
for base in [os.path.join(ROOT, "reports/tau_at_v5"), HERE]:
    for d in sorted(os.listdir(base)):
        p = os.path.join(base, d)
        if os.path.isfile(os.path.join(p, "summary.json")):
            rows.append(summary(p))
with open(os.path.join(ROOT, "reports/table1/radius_ca0.05_eb0/runs.csv")) as f:
    for m in csv.DictReader(f):
        a, v, eta = float(m["radius"]), float(m["V"]), float(m["eta"])
        if (a == 8.0 and eta == 0.0) or (a == 5.0 and v == 5.0 and eta > 0.0):
            rows.append({
                "a": a, "V": v, "eta": eta, "tau": 2.0, "tau_in": v * 1.5 + 0.5,
                "kind": "paper", "held": None,
                "kts": float(m["k_tau_s"]), "ktr": float(m["k_tau_r"]),
                "D": float(m["D_stop"]), "theta": float("nan"),
            })


def lam_in(r):
    if r["kind"] == "follow":
        return (r["held"] - 0.5) * LQ
    return (r["tau_in"] - 0.5) * LQ


def rates(r):
    if r["kind"] == "paper":
        return "paper"
    return "follow" if r["held"] == r["tau"] else "follow, Λ of τ = %g" % r["held"]


rows.sort(key=lambda r: (r["a"], -r["V"], r["eta"], r["tau"], r["kind"] != "paper", r["held"] or 0))
print("| a | V | η | τ (τ_in) | rates | Λ_q inside | kτ_s | kτ_r | D at stop (kt = 8) | θ/π at stop |")
print("|---|---|---|---|---|---|---|---|---|---|")
for r in rows:
    th = "" if math.isnan(r["theta"]) else "%.4f" % r["theta"]
    print("| %g | %g | %g | %g (%g) | %s | %.3f | %.4f | %.4f | %.4f | %s |" % (
        r["a"], r["V"], r["eta"], r["tau"], r["tau_in"], rates(r), lam_in(r),
        r["kts"], r["ktr"], r["D"], th))

print()
print("Change from the smallest to the largest τ (%, of the smallest τ's value), per a, V, η and")
print("rates (Λ held at each run's own τ):")
print()
print("| a | V | η | rates | τ | kτ_s | kτ_r | D |")
print("|---|---|---|---|---|---|---|---|")
groups = {}
for r in rows:
    if r["kind"] == "follow" and r["held"] != r["tau"]:
        continue
    groups.setdefault((r["a"], r["V"], r["eta"], r["kind"]), []).append(r)
for (a, v, eta, kind), rs in sorted(groups.items(), key=lambda g: (g[0][0], -g[0][1], g[0][2], g[0][3])):
    if len(rs) < 2:
        continue
    rs.sort(key=lambda r: r["tau"])
    lo, hi = rs[0], rs[-1]
    pct = lambda q: 100 * (hi[q] - lo[q]) / lo[q]
    print("| %g | %g | %g | %s | %g → %g | %+.2f | %+.2f | %+.2f |" % (
        a, v, eta, kind, lo["tau"], hi["tau"], pct("kts"), pct("ktr"), pct("D")))
