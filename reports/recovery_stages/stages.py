#!/usr/bin/env python3
"""Where in the recovery the resolution error of k tau_r sits (issue 13). For every run folder
under ROOT (a `capsule run` output: summary.json, timeseries.csv) with a recovery phase: the
local relaxation time over windows of strain after the stop, from a least-squares line through
ln D(kt) (D = D_xy), beside the run's eq. 4.2 fit (amplitude pinned at D_stop, the whole
recovery, from summary.json). Runs are grouped by (Ca, kernel, radius correction, mesh level, τ); for each
group with three or more radii, each column's Richardson extrapolation in 1/a through the
three largest radii and its observed order. Usage (from the repository root):

    python3 reports/recovery_stages/stages.py reports/recovery_stages
"""
import csv
import json
import math
import pathlib
import sys

SUPPORT = {"cosine": 4, "peskin4": 4, "roma3": 3}  # kernel widths w in lattice spacings

# Windows in kt after the stop. A window is used only where D stays above FLOOR in it: below
# that the residual deformation (1e-4 to 2e-3 at the end of these runs) bends ln D.
WINDOWS = [(0.0, 0.25), (0.25, 0.5), (0.5, 1.0), (1.0, 1.5), (1.5, 2.0)]
FLOOR = 0.1  # as a fraction of D at the stop


def local_tau(t, d, lo, hi, floor):
    """-1 / slope of ln D against kt over lo <= t <= hi (least squares), or None."""
    pts = [(x, math.log(y)) for x, y in zip(t, d) if lo <= x <= hi]
    if len(pts) < 3 or any(y <= floor for x, y in zip(t, d) if lo <= x <= hi):
        return None
    n = len(pts)
    mx = sum(p[0] for p in pts) / n
    my = sum(p[1] for p in pts) / n
    sxx = sum((p[0] - mx) ** 2 for p in pts)
    sxy = sum((p[0] - mx) * (p[1] - my) for p in pts)
    return -sxx / sxy


def richardson(h, y):
    """(limit, order) through three (h, y), h decreasing; None unless the differences keep one
    sign and an order in [0.05, 8] fits them (a script-side copy of
    `src/analysis/convergence.rs::richardson`, which Python cannot call)."""
    d1, d2 = y[1] - y[0], y[2] - y[1]
    if d1 == 0 or d2 == 0 or (d1 > 0) != (d2 > 0):
        return None
    f = lambda p: (h[0] ** p - h[1] ** p) / (h[1] ** p - h[2] ** p) - d1 / d2
    lo, hi = 0.05, 8.0
    if f(lo) * f(hi) > 0:
        return None
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if f(lo) * f(mid) <= 0:
            hi = mid
        else:
            lo = mid
    p = 0.5 * (lo + hi)
    c = d2 / (h[2] ** p - h[1] ** p)
    return y[2] - c * h[2] ** p, p


root = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else ".")
groups = {}
for s in sorted(root.glob("*/summary.json")):
    j = json.loads(s.read_text())
    rows = list(csv.DictReader(open(s.parent / "timeseries.csv")))
    rec = [r for r in rows if r["phase"] in ("recovery", "done")]
    if len(rec) < 10:
        continue
    t0 = float(rec[0]["kt"])
    t = [float(r["kt"]) - t0 for r in rec]
    d = [float(r["D_xy"]) for r in rec]
    sc = j["scene"]
    key = (
        sc["physics"]["Ca"],
        sc["numerics"].get("kernel", "cosine"),
        sc["numerics"].get("radius_correction", "none"),
        sc["capsule"]["mesh_level"],
        sc["numerics"]["tau"],
    )
    taus = [local_tau(t, d, lo, hi, FLOOR * d[0]) for lo, hi in WINDOWS]
    fit = (j.get("recovery_fit") or {}).get("k_tau", float("nan"))
    resp = (j.get("response_fit") or {}).get("k_tau", float("nan"))
    groups.setdefault(key, []).append((j["lattice"]["a"], d[0], resp, fit, taus))

head = " | ".join(f"{lo}–{hi}" for lo, hi in WINDOWS)
for key in sorted(groups):
    ca, kernel, corr, level, tau = key
    runs = sorted(groups[key])
    print(f"\n### Ca = {ca}, kernel {kernel}, radius correction {corr}, mesh level {level}, τ = {tau}\n")
    print(f"| a | D at stop | kτ_s (eq. 4.1) | kτ_r (eq. 4.2) | local kτ, kt after the stop: {head} |")
    print("|---|---|---|---|" + "---|" * len(WINDOWS))
    for a, d0, resp, fit, taus in runs:
        cells = " | ".join("–" if x is None else f"{x:.4f}" for x in taus)
        print(f"| {a} | {d0:.4f} | {resp:.4f} | {fit:.4f} | {cells} |")
    if len(runs) < 3:
        continue
    top = runs[-3:]
    h = [1.0 / r[0] for r in top]
    print(f"\nRichardson in 1/a through a = {', '.join(str(r[0]) for r in top)}:\n")
    cols = [("kτ_s (eq. 4.1)", [r[2] for r in top]), ("kτ_r (eq. 4.2)", [r[3] for r in top])]
    cols += [(f"local kτ over kt {lo}–{hi} after the stop", [r[4][i] for r in top]) for i, (lo, hi) in enumerate(WINDOWS)]
    for label, y in cols:
        if any(v is None or v != v for v in y):
            continue
        r = richardson(h, y)
        vals = ", ".join(f"{v:.4f}" for v in y)
        if r is None:
            print(f"- {label}: {vals}: not monotone, no order")
        else:
            lim, p = r
            print(f"- {label}: {vals}: limit {lim:.4f}, order {p:.2f}, a = {top[-1][0]} {100 * (y[2] / lim - 1):+.1f} % from it")


def line(x, y):
    """Least-squares (intercept, slope)."""
    n = len(x)
    mx, my = sum(x) / n, sum(y) / n
    c = sum((u - mx) * (v - my) for u, v in zip(x, y)) / sum((u - mx) ** 2 for u in x)
    return my - c * mx, c


# The same runs but for the kernel: k tau_r against the kernel's width over the radius, w/a.
pairs = {}
for (ca, kernel, corr, level, tau), runs in groups.items():
    pairs.setdefault((ca, corr, level, tau), {})[kernel] = sorted(runs)
for (ca, corr, level, tau), by_kernel in sorted(pairs.items()):
    if len(by_kernel) < 2:
        continue
    print(f"\n### k tau_r = L + C (w/a)^p, one line per kernel: Ca = {ca}, correction {corr}, level {level}, τ = {tau}\n")
    for p in (1.0, 1.5, 2.0):
        fits = []
        for kernel, runs in sorted(by_kernel.items()):
            w = SUPPORT[kernel]
            L, _ = line([(w / r[0]) ** p for r in runs], [r[3] for r in runs])
            fits.append(f"{kernel} (w = {w}, a = {', '.join(str(r[0]) for r in runs)}) L = {L:.3f}")
        print(f"- p = {p}: " + "; ".join(fits))
