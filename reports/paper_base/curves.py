#!/usr/bin/env python3
"""Compares the D_xy(kt) curves of two runs (their timeseries.csv) on the first run's
samples, the second linearly interpolated: the largest |difference| per phase and the
difference at a few strains. Usage:

    python3 reports/paper_base/curves.py RUN_A RUN_B
"""
import bisect
import csv
import pathlib
import sys


def series(folder):
    with open(pathlib.Path(folder) / "timeseries.csv") as f:
        rows = list(csv.DictReader(f))
    return [(float(r["kt"]), r["phase"], float(r["D_xy"])) for r in rows]


def at(s, kt):
    ks = [r[0] for r in s]
    i = bisect.bisect_left(ks, kt)
    if i == 0:
        return s[0][2]
    if i >= len(s):
        return None
    (k0, _, d0), (k1, _, d1) = s[i - 1], s[i]
    return d0 + (d1 - d0) * (kt - k0) / (k1 - k0)


a, b = series(sys.argv[1]), series(sys.argv[2])
worst = {}
for kt, phase, d in a:
    e = at(b, kt)
    if e is None or kt == 0:
        continue
    if abs(d - e) > abs(worst.get(phase, (0, 0.0))[1]):
        worst[phase] = (kt, d - e)
for phase, (kt, diff) in worst.items():
    print(f"{phase}: largest |D_A - D_B| = {abs(diff):.2e} at kt = {kt:.3f} (D_A = {at(a, kt):.5f})")
for kt in (0.1, 0.25, 0.5, 1, 2, 4, 10, 12, 15, 20):
    da, db = at(a, kt), at(b, kt)
    if da is not None and db is not None and kt <= a[-1][0]:
        print(f"kt = {kt}: D_A = {da:.5f}, D_B = {db:.5f}, D_A - D_B = {da - db:+.2e}")
