#!/usr/bin/env python3
"""The sampled model's estimators, drawn again offline from every place of a
trace. Input: the CSV that `bench_sampled TRACE --places-out FILE --full-only`
(or `--full`) writes, one row per place with its cycles in the cycle model's
whole run, its events, its compressed bytes and its rank in image order.
Since a unit's measure depends only on its place, a sample drawn here from
those rows is what the model would measure, less the bias of a unit's edges
(which the model's bias probes measure; the rows hold the whole run's cycles,
which have none). For each number of units, estimator and stratum order it
draws the sample as the model does (one place at random in each of m equal
strata, the model's seeds 1..D) and prints the rms error against the whole
trace, the mean and largest 95% half-width the estimator claims, and how
often the interval holds the answer.

    .venv/bin/python scripts/sampled_study.py PLACES.csv [--units 64,128] [--draws 400]

Estimators: ratio to events (the model's below 16 units), regression on an
intercept and events, and on an intercept, events and compressed bytes (the
model's from 16 units). Orders: image (the model's) and cost (compressed
bytes per event, for comparison).
"""
from __future__ import annotations

import argparse
import csv
import sys

import numpy as np

M64 = (1 << 64) - 1


def mix64(x: int) -> int:
    """sim/core/hash_view.h mix64."""
    x ^= x >> 30
    x = (x * 0xBF58476D1CE4E5B9) & M64
    x ^= x >> 27
    x = (x * 0x94D049BB133111EB) & M64
    x ^= x >> 31
    return x


def draw(seed: int, level: int, k: int, lo: int, hi: int) -> int:
    """The sampled model's place in stratum k of `level` strata."""
    return lo + mix64(mix64(seed ^ ((level * 0x9E3779B97F4A7C15) & M64)) ^ k) % (hi - lo)


def t975(dof: int) -> float:
    """rtl_model/model/sampled_model.cpp student_t975."""
    table = [0, 12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160, 2.145,
             2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045,
             2.042]
    if dof <= 0:
        return float("inf")
    if dof <= 30:
        return table[dof]
    z, n = 1.959964, float(dof)
    return z + (z ** 3 + z) / (4 * n) + (5 * z ** 5 + 16 * z ** 3 + 3 * z) / (96 * n * n)


def estimate(kind: str, y, x, c, pool: int, pool_x: float, pool_c: float):
    """(pool total, standard error, dof) as the model computes them."""
    m = len(y)
    if kind == "ratio":
        r = y.sum() / x.sum()
        total, e, params = r * pool_x, y - r * x, 1
    else:
        cols, pops = ([x], [pool_x]) if kind == "regression on events" else ([x, c], [pool_x, pool_c])
        a = np.column_stack([np.ones(m), *cols])
        b, *_ = np.linalg.lstsq(a, y, rcond=None)
        total, e, params = b[0] * pool + float(np.dot(b[1:], pops)), y - a @ b, 1 + len(cols)
    dof = m - params
    v = np.sum(np.diff(e) ** 2) / (2 * (m - 1)) * (m - 1) / dof
    return total, pool * np.sqrt(v * max(0.0, 1 - m / pool) / m), dof


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("places", help="CSV of bench_sampled --places-out --full-only")
    ap.add_argument("--units", default="32,64,128", help="sample sizes, comma-separated")
    ap.add_argument("--draws", type=int, default=400, help="samples drawn per setting (the model's seeds 1..N)")
    a = ap.parse_args(argv)
    with open(a.places) as f:
        rows = list(csv.DictReader(f))
    if not rows or "cycles_in_full_run" not in rows[0]:
        print(f"{a.places}: not a CSV of bench_sampled --places-out --full-only", file=sys.stderr)
        return 2
    d = {k: np.array([float(r[k]) for r in rows]) for k in ("rank", "rays", "events", "compressed_bytes",
                                                            "cycles_in_full_run")}
    if not d["cycles_in_full_run"].any():
        print(f"{a.places}: no whole-run cycles (run bench_sampled with --full or --full-only)", file=sys.stderr)
        return 2
    n = d["rays"].sum()
    last = d["rank"] < 0
    keep = ~last
    o = np.argsort(d["rank"][keep])
    Y, X, C = (d[k][keep][o] for k in ("cycles_in_full_run", "events", "compressed_bytes"))
    tail = d["cycles_in_full_run"][last].sum()
    pool, pool_x, pool_c = len(Y), X.sum(), C.sum()
    truth = (tail + Y.sum()) / n
    print(f"{a.places}: {pool + 1} places, {truth:.4f} cycles/ray in the whole run")
    print(f"{'order':6} {'units':>5} {'estimator':44} {'rms error':>9} {'bound':>7} {'largest':>7} {'holds':>6}")
    for order in ("image", "cost"):
        perm = np.arange(pool) if order == "image" else np.argsort(C / X, kind="stable")
        y, x, c = Y[perm], X[perm], C[perm]
        for m in (int(u) for u in a.units.split(",")):
            if m < 2 or m > pool // 2:
                continue
            for kind in ("ratio", "regression on events", "regression on events and compressed bytes"):
                errs, bounds, holds = [], [], 0
                for seed in range(1, a.draws + 1):
                    idx = np.array([draw(seed, m, k, k * pool // m, (k + 1) * pool // m) for k in range(m)])
                    total, se, dof = estimate(kind, y[idx], x[idx], c[idx], pool, pool_x, pool_c)
                    est, half = (tail + total) / n, t975(dof) * se / n
                    errs.append(est / truth - 1)
                    bounds.append(half / est)
                    holds += abs(est - truth) <= half
                errs, bounds = np.array(errs), np.array(bounds)
                print(f"{order:6} {m:5d} {kind:44} {100 * np.sqrt(np.mean(errs ** 2)):8.3f}% {100 * bounds.mean():6.3f}% "
                      f"{100 * bounds.max():6.3f}% {holds / a.draws:6.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
