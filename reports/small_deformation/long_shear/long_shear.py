"""The elastic capsule's D over a long shear at small Ca (reports/small_deformation/README.md,
"Why"): where D/Ca peaks, what it is at the end, and the excursion in D. Reads the runs made by

    for r in a5_ca0.003125 a5_ca0.00625 a5_ca0.0125 a5_ca0.025 a10_ca0.003125; do
      cargo run --release -- run reports/small_deformation/long_shear/$r/scene.toml \
        --out reports/small_deformation/runs/long_shear/$r
    done

and prints a markdown table: python3 reports/small_deformation/long_shear/long_shear.py
"""
import csv
import pathlib
import tomllib

here = pathlib.Path(__file__).parent
runs = here.parent / "runs" / "long_shear"
print("| run | a | Ca | kt end | D/Ca at kt 0.25-0.5 | peak D/Ca (kt) | D/Ca at the end | peak - end in D | D/Ca range from kt 0.3 on |")
print("|---|---|---|---|---|---|---|---|---|")
for scene in sorted(here.glob("*/scene.toml")):
    name = scene.parent.name
    s = tomllib.loads(scene.read_text())
    a, ca = s["capsule"]["radius"], s["physics"]["Ca"]
    rows = [(float(r["kt"]), float(r["D_xy"])) for r in csv.DictReader(open(runs / name / "timeseries.csv"))]
    w = [d for kt, d in rows if 0.25 <= kt <= 0.5]
    late = [d for kt, d in rows if kt >= 0.3]
    kt_peak, d_peak = max(rows, key=lambda r: r[1])
    end = rows[-1][1]
    print(f"| {name} | {a} | {ca} | {rows[-1][0]:.1f} | {sum(w) / len(w) / ca:.4f} | {d_peak / ca:.4f} ({kt_peak:.2f}) | {end / ca:.4f} | {d_peak - end:.5f} | {min(late) / ca:.4f}-{max(late) / ca:.4f} |")
