"""What f32 storage and f32 arithmetic move in a capsule run, against f64 (same scene otherwise).

Reads runs/<case>_<precision>/{timeseries.csv,summary.json}; prints a Markdown table of the
largest difference over the whole time series in D_xy and theta, and the relative change of
the fitted k tau_s, k tau_r and of D at the stop. Run from this folder: python3 compare.py
"""
import csv, json, os

def series(d):
    with open(os.path.join(d, "timeseries.csv")) as f:
        return list(csv.DictReader(f))

def summary(d):
    with open(os.path.join(d, "summary.json")) as f:
        return json.load(f)

cases = sorted({n.rsplit("_f", 1)[0] for n in os.listdir("runs")})
print("| case | precision | max abs dD_xy | max abs dtheta (rad) | k tau_s (rel. change) | k tau_r (rel. change) | D at stop (rel. change) | wall s |")
print("|---|---|---|---|---|---|---|---|")
for c in cases:
    ref = f"runs/{c}_f64"
    if not os.path.isdir(ref):
        continue
    a, sa = series(ref), summary(ref)
    fit = lambda s, k: (s.get(k) or {}).get("k_tau")
    fmt = lambda v: "(no fit: segment)" if v is None else f"{v:.6f}"
    print(f"| {c} | f64 | | | {fmt(fit(sa, 'response_fit'))} | {fmt(fit(sa, 'recovery_fit'))} | {sa['at_stop']['D_xy']:.6f} | {sa['cost']['wall_seconds']:.1f} |")
    for p in ["f32", "f32_math"]:
        d = f"runs/{c}_{p}"
        if not os.path.isdir(d):
            continue
        b, sb = series(d), summary(d)
        assert len(a) == len(b)
        dD = max(abs(float(x["D_xy"]) - float(y["D_xy"])) for x, y in zip(a, b))
        dth = max(abs(float(x["theta"]) - float(y["theta"])) for x, y in zip(a, b))
        def rel(k):
            x, y = fit(sa, k), fit(sb, k)
            return "" if x is None else f"{(y - x) / x:+.1e}"
        dstop = (sb["at_stop"]["D_xy"] - sa["at_stop"]["D_xy"]) / sa["at_stop"]["D_xy"]
        print(f"| {c} | {p} | {dD:.1e} | {dth:.1e} | {rel('response_fit')} | {rel('recovery_fit')} | {dstop:+.1e} | {sb['cost']['wall_seconds']:.1f} |")
