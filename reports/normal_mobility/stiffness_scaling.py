#!/usr/bin/env python3
"""Table 1's recovery times scaled by a model that also moves bending and membrane viscosity
to the marker radius.

Usage (from the repository root):

    python3 reports/normal_mobility/stiffness_scaling.py > reports/normal_mobility/stiffness_scaling.md

`table1_scaling.py` scales each member's kτ by r_inf · a/a_m: the shell of marker radius
a_m = a − δ moves r_inf times as fast as a continuum shell, and a continuum capsule of radius
a_m with the scene's E_s (set from Ca at the target radius a) relaxes a_m/a times as fast as
one of radius a. That holds for the elastic capsule and fails with bending (it over-corrects).
But the scene's E_B (= Eb a² E_s) and μ_s (= η a μ_c) are set at the target radius too, and
they do not scale like E_s. For the shape mode that recovers, with x = a/a_m,

    τ(R) = (c_f μ / r + c_m μ_s / R) / (c_e E_s / R + c_b E_B / R³)

(fluid drag ∝ μ with the shell's mobility r, membrane drag ∝ μ_s/R, elastic stiffness ∝ E_s/R,
bending ∝ E_B/R³; the fluid's drag taken at the shell's radius, as in table1_scaling), so
the target's time is the lattice's times

    F = [(1 + m) / (1/r_inf + m x)] · [(x + β x³) / (1 + β)],

with β = c_b E_B / (c_e E_s a²) the bending stiffness over the elastic one at the target radius
and m = c_m μ_s / (c_f μ a) the membrane drag over the fluid's. β = m = 0 gives
table1_scaling's r_inf · x. β and m are read from the capsules' own ratios at the largest
radius, not from the radii being compared: β = kτ_r(Eb = 0)/kτ_r(Eb = 0.025) − 1 at η = 0,
both scaled by the model (a fixed point; the model makes β independent of V: the script prints
it at each V); m = kτ_r(η)/kτ_r(η = 0) − 1 at
Eb = 0, the same V, from the values scaled with this model at the largest radius (a fixed
point, a few iterations). If the model holds, the scaled kτ_r does not depend on a. Last, the
runs of `eb_at_marker/` and `mu_s_at_marker/` (E_B or μ_s put at the marker radius in the
scene) against what the model predicts for them from the standard members. The a = 12.5 members are on 5120
triangles, the a = 5 and 8 members on 1280: the last column compares one mesh.
kτ_s is not a relaxation of one mode (the response runs through the whole shear), so it is
not scaled here.
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import table1_scaling as t1  # noqa: E402

ROWS = [
    ("Ca = 0.05", {0.0: ["radius_ca0.05_eb0", "a12.5_one_v_ca0.05_eb0"],
                   0.025: ["radius_ca0.05_eb0.025", "a12.5_one_v_ca0.05_eb0.025"]}),
]


def factor(r, x, beta, m, moved=()):
    """The target's time over the lattice's. `moved` names the moduli the run set at the
    marker radius instead of the target one ("E_B": Eb (a_m/a)², "mu_s": η a_m/a): their
    factor of x is then gone."""
    xb = 1.0 if "E_B" in moved else x ** 2
    xm = 1.0 if "mu_s" in moved else x
    return (1 + m) / (1 / r + m * xm) * (x + beta * x * xb) / (1 + beta)


# Runs with a modulus put at the marker radius (the test of Result 5), by folder and modulus.
MOVED = [("reports/normal_mobility/eb_at_marker", "E_B"),
         ("reports/normal_mobility/mu_s_at_marker", "mu_s")]


def collect(folders, r_of):
    """{(V, eta): [(a, r_inf, x, kt_r)]}, radii ascending."""
    out = {}
    for folder in folders:
        for a, v, eta, _kts, ktr in t1.members(folder):
            am = round(a - t1.OFFSET, 3)
            out.setdefault((v, eta), []).append((a, r_of[(am, v)], a / am, ktr))
    return {k: sorted(v) for k, v in out.items()}


def main():
    r_of = t1.mobility()
    print("# Table 1's recovery times with bending and membrane viscosity at the marker radius\n")
    print("`python3 reports/normal_mobility/stiffness_scaling.py` (the model in its docstring).\n")
    models = {}
    for title, by_eb in ROWS:
        data = {eb: collect(f, r_of) for eb, f in by_eb.items()}
        # beta from the largest common radius of each V at eta = 0: the elastic member scaled
        # with beta = m = 0 (the elastic model, which holds at Eb = 0, eta = 0), the bending
        # member with the beta being found.
        betas = {}
        for (v, eta), rows in data[0.025].items():
            if eta != 0.0 or (v, 0.0) not in data[0.0]:
                continue
            e = data[0.0][(v, 0.0)][-1]
            b = rows[-1]
            a_common = min(e[0], b[0])
            e = [r for r in data[0.0][(v, 0.0)] if r[0] == a_common][0]
            b = [r for r in rows if r[0] == a_common][0]
            beta = 0.0
            for _ in range(50):  # a fixed point: the bending member scaled with its own beta
                beta = (e[3] * factor(e[1], e[2], 0, 0)) / (b[3] * factor(b[1], b[2], beta, 0)) - 1
            betas[v] = beta
        beta = sum(betas.values()) / len(betas)
        print(f"## {title}\n")
        print("β = kτ_r(Eb = 0)/kτ_r(Eb = 0.025) − 1 at η = 0, each scaled by the model, at the largest common radius: "
              + ", ".join(f"V = {v}: {b:.3f}" for v, b in sorted(betas.items()))
              + f"; used: their mean {beta:.3f}.\n")
        for eb in sorted(data):
            bt = beta if eb > 0 else 0.0
            table = data[eb]
            # m per (V, eta) from the largest radius, a fixed point of the model's scaling.
            ms = {}
            for (v, eta), rows in table.items():
                if eta == 0.0:
                    continue
                base = table[(v, 0.0)]
                m = 0.0
                for _ in range(50):
                    a_top = rows[-1]
                    b_same = [r for r in base if r[0] == a_top[0]][0]
                    num = a_top[3] * factor(a_top[1], a_top[2], bt, m)
                    den = b_same[3] * factor(b_same[1], b_same[2], bt, 0.0)
                    m = num / den - 1
                ms[(v, eta)] = m
            models[eb] = (bt, ms, table)
            print(f"### Eb = {eb}\n")
            print("| V | η | m | a | kτ_r raw | r_inf · a/a_m | this model | spread raw / r_inf · a/a_m / this model | the same over a = 5, 8 (one mesh) |")
            print("|---|---|---|---|---|---|---|---|---|")
            for (v, eta) in sorted(table):
                rows = table[(v, eta)]
                m = ms.get((v, eta), 0.0)
                raw = [r[3] for r in rows]
                old = [r[3] * factor(r[1], r[2], 0, 0) for r in rows]
                new = [r[3] * factor(r[1], r[2], bt, m) for r in rows]
                low = [k for k, r in enumerate(rows) if r[0] <= 8.0]

                def three(vals):
                    return " / ".join(f"{t1.spread(v):.1f} %" for v in vals)

                for k, r in enumerate(rows):
                    tail = (three([raw, old, new]) + " | " + three([[v[i] for i in low] for v in (raw, old, new)])
                            if k == 0 else " | ")
                    mm = f"{m:.3f}" if k == 0 else ""
                    print(f"| {v} | {eta} | {mm} | {r[0]} | {raw[k]:.4f} | {old[k]:.4f} | {new[k]:.4f} | {tail} |")
            print()
    marker_runs(models, r_of)


def marker_runs(models, r_of):
    """Each run with a modulus at the marker radius against the model's prediction: the
    standard member at the same a, V and target moduli, scaled to the target by the model,
    then taken back to the lattice with that modulus moved."""
    print("## Runs with a modulus at the marker radius (Ca = 0.05)\n")
    print("| run | a | V | Eb, η of the target | raw kτ_r | predicted | deviation | scaled by the model | the standard member: raw, scaled |")
    print("|---|---|---|---|---|---|---|---|---|")
    import glob
    import json
    for folder, modulus in MOVED:
        for p in sorted(glob.glob(os.path.join(t1.ROOT, folder, "*/summary.json"))):
            s = json.load(open(p))
            sc = s["scene"]
            a, ph = sc["capsule"]["radius"], sc["physics"]
            am = round(a - t1.OFFSET, 3)
            x = a / am
            eb = ph["Eb"] * (x ** 2 if modulus == "E_B" else 1.0)
            eta = ph["eta"] * (x if modulus == "mu_s" else 1.0)
            eb, eta = round(eb, 4), round(eta, 3)
            bt, ms, table = models[eb]
            m = ms.get((ph["V"], eta), 0.0)
            std = [row for row in table[(ph["V"], eta)] if row[0] == a][0]
            r = r_of[(am, ph["V"])]
            target = std[3] * factor(r, x, bt, m)
            f = factor(r, x, bt, m, (modulus,))
            pred = target / f
            ktr = s["recovery_fit"]["k_tau"]
            print(f"| {os.path.relpath(os.path.dirname(p), t1.ROOT)} | {a} | {ph['V']} | {eb}, {eta} | "
                  f"{ktr:.4f} | {pred:.4f} | {100 * (ktr / pred - 1):+.2f} % | {ktr * f:.4f} | "
                  f"{std[3]:.4f}, {target:.4f} |")
    print()


if __name__ == "__main__":
    main()
