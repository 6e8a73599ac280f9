"""Tabulates runs/viscosity_rebuild (made by `capsule sweep scenes/sweeps/viscosity_rebuild.toml
--out runs/viscosity_rebuild`) into rebuilds.csv: each run's tolerance, rebuild count, wall time
and fitted times, with the relative change against the tolerance-0 run of the same V.
Usage: python3 reports/viscosity_rebuild/tabulate.py runs/viscosity_rebuild > reports/viscosity_rebuild/rebuilds.csv"""
import json, pathlib, sys

rows = []
for s in sorted(pathlib.Path(sys.argv[1]).glob("runs/*/summary.json")):
    j = json.loads(s.read_text())
    rows.append(dict(
        V=j["scene"]["physics"]["V"],
        tol=j["scene"]["numerics"].get("viscosity_rebuild", 0.0),
        steps=j["cost"]["steps"],
        rebuilds=j["cost"]["viscosity_rebuilds"],
        wall=j["cost"]["wall_seconds"],
        D_stop=j["at_stop"]["D_xy"],
        kts=j["response_fit"]["k_tau"],
        ktr=j["recovery_fit"]["k_tau"],
    ))
rows.sort(key=lambda r: (r["V"], r["tol"]))
ref = {r["V"]: r for r in rows if r["tol"] == 0.0}
print("V,viscosity_rebuild,steps,rebuilds,wall_seconds,D_stop,k_tau_s,k_tau_r,rel_change_D_stop,rel_change_k_tau_s,rel_change_k_tau_r")
for r in rows:
    b = ref[r["V"]]
    rel = lambda k: (r[k] - b[k]) / b[k]
    print(f'{r["V"]},{r["tol"]},{r["steps"]},{r["rebuilds"]},{r["wall"]:.1f},{r["D_stop"]:.6f},'
          f'{r["kts"]:.6f},{r["ktr"]:.6f},{rel("D_stop"):.2e},{rel("kts"):.2e},{rel("ktr"):.2e}')
