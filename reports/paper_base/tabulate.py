#!/usr/bin/env python3
"""Tabulates the runs in this folder (each subfolder a `capsule run` output) from their
summary.json: the lattice, the cost and the paper's four answers. Usage:

    python3 reports/paper_base/tabulate.py reports/paper_base
"""
import json
import pathlib
import sys

def fit(f):
    """k tau of a fit, or '-' where the run has none (a shear-only segment)."""
    return f'{f["k_tau"]:.4f}' if "k_tau" in f else "-"


root = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else ".")
rows = []
for s in sorted(root.glob("*/summary.json")):
    j = json.loads(s.read_text())
    lat, cost, sc = j["lattice"], j["cost"], j["scene"]
    rows.append(
        (
            s.parent.name,
            lat["a"],
            sc["capsule"]["mesh_level"],
            sc["numerics"]["tau"],
            f'{lat["nx"]} x {lat["ny"]} x {lat["nz"]}',
            cost["steps"],
            f'{cost["cell_updates"]:.3e}',
            cost["threads"],
            f'{cost["wall_seconds"]:.0f}',
            f'{cost["MLUPS"]:.1f}',
            f'{j["at_stop"]["D_xy"]:.5f}',
            fit(j["response_fit"]),
            j["response_fit"].get("rule", "-"),
            fit(j["recovery_fit"]),
            f'{j["max_volume_drift"]:.1e}',
        )
    )
head = (
    "run", "a", "mesh level", "tau", "lattice", "steps", "cell updates", "threads",
    "wall s", "MLUPS", "D at stop", "k tau_s", "rule", "k tau_r", "volume drift",
)
print("| " + " | ".join(head) + " |")
print("|" + "---|" * len(head))
for r in rows:
    print("| " + " | ".join(str(x) for x in r) + " |")
