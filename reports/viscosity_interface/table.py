"""The viscosity-interface table of README.md, from the committed summaries.

    python3 reports/viscosity_interface/table.py > reports/viscosity_interface/table.md

The runs here (each with the mobility.json of `capsule mobility`), beside the paper's
interface (on the markers) with the radius correction: reports/tau_at_v5/v5_tau2.0 (a = 5),
the radius ensemble's a = 8 member (reports/table1/radius_ca0.05_eb0/runs.csv) with r_inf
of their shells from reports/normal_mobility/table1_scaling.md, and the a = 12.5 Table 1
member (reports/table1/a12.5_one_v_ca0.05_eb0, 5120 triangles; r_inf from its
`capsule mobility`, 0.97516).
"""
import csv
import json
import os

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))


def from_summary(path, label):
    s = json.load(open(os.path.join(path, "summary.json")))
    n = s["scene"]["numerics"]
    row = {
        "label": label, "a": s["lattice"]["a"],
        "correction": n.get("radius_correction", "none"),
        "interface": n.get("viscosity_interface", "markers"),
        "level": s["scene"]["capsule"]["mesh_level"],
        "kts": s["response_fit"]["k_tau"], "ktr": s["recovery_fit"]["k_tau"],
        "D": s["at_stop"]["D_xy"], "factor": None,
    }
    m = os.path.join(path, "mobility.json")
    if os.path.isfile(m):
        row["factor"] = json.load(open(m))["factor"]
    return row


rows = [from_summary(os.path.join(HERE, d), d) for d in sorted(os.listdir(HERE))
        if os.path.isfile(os.path.join(HERE, d, "summary.json"))]
rows.append(from_summary(os.path.join(ROOT, "reports/tau_at_v5/v5_tau2.0"), "tau_at_v5/v5_tau2.0"))
rows[-1]["factor"] = 0.85461 * 5.0 / 4.508  # table1_scaling.md, V = 5, a = 5
with open(os.path.join(ROOT, "reports/table1/radius_ca0.05_eb0/runs.csv")) as f:
    for m in csv.DictReader(f):
        if float(m["radius"]) == 8.0 and float(m["V"]) == 5.0 and float(m["eta"]) == 0.0:
            rows.append({
                "label": "table1/radius_ca0.05_eb0 (runs.csv)", "a": 8.0,
                "correction": "hydrodynamic", "interface": "markers", "level": 3,
                "kts": float(m["k_tau_s"]), "ktr": float(m["k_tau_r"]), "D": float(m["D_stop"]),
                "factor": 0.93996 * 8.0 / 7.508,
            })
member = os.path.join(ROOT, "reports/table1/a12.5_one_v_ca0.05_eb0/runs/V-5.0_eta-0.0-4f8d0dca")
rows.append(from_summary(member, "table1/a12.5_one_v_ca0.05_eb0 V = 5"))
rows[-1]["factor"] = 0.97516 * 12.5 / 12.008  # capsule mobility of the member

rows.sort(key=lambda r: (r["correction"], r["interface"], r["a"]))
print("| radius correction | viscosity interface | a | triangles | kτ_s | kτ_r | kτ_r scaled | D at stop (kt = 8) | run |")
print("|---|---|---|---|---|---|---|---|---|")
for r in rows:
    sc = f"{r['ktr'] * r['factor']:.4f}" if r["factor"] else "–"
    print(f"| {r['correction']} | {r['interface']} | {r['a']:g} | {20 * 4 ** r['level']} | {r['kts']:.4f} "
          f"| {r['ktr']:.4f} | {sc} | {r['D']:.4f} | {r['label']} |")
