"""Speed against accuracy of the unit models, measured in one run.

For each trace: the cycle model (the reference), the functional model, and
the sampled model at several sample sizes and target errors, each with
--seeds sample seeds (a sample's error is one draw; several show its spread).
Each run's host time is the model's own CPU time (`sim_cpu_seconds`, else
`sim_seconds`): what its thread spent simulating, not process start-up, and
not lowered by other jobs on a loaded machine. Its error is |cycles per ray -
cycle model's| / cycle model's. Writes into --out: speed_accuracy.csv and
.json (one row per run), speed_accuracy_summary.csv (one row per scene, ray
type, model and setting: mean and largest error, claimed bound, speed) and
speed_accuracy.png (one panel per scene and ray type).

    python -m trailsim_analysis speed-accuracy TRACE... [--out DIR] [--seeds N]
"""
from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
from pathlib import Path

from trailsim_analysis import charts
from trailsim_analysis.binary import find_trailsim
from trailsim_analysis.files import atomic_write_json, replace_into

# (setting name, extra replay arguments) of the sampled model: its default
# unit (1024 rays), warm-up and cache warming (trailsim replay --help), more
# and more units; then longer units; then target errors.
SAMPLED_SETTINGS = [
    ("units=16", ["--units", "16"]),
    ("units=32", ["--units", "32"]),
    ("units=64", ["--units", "64"]),
    ("units=128", ["--units", "128"]),
    ("units=256", ["--units", "256"]),
    # Fewer, longer units: the warm-up and cache warming of each is paid once.
    ("units=64 of 2048 rays", ["--units", "64", "--unit-rays", "2048"]),
    ("units=32 of 4096 rays", ["--units", "32", "--unit-rays", "4096"]),
    ("target=2%", ["--target-error", "0.02", "--units", "16"]),
    ("target=1%", ["--target-error", "0.01", "--units", "16"]),
]


def host_seconds(j: dict) -> float:
    """The model's CPU seconds (its own thread), else its wall seconds."""
    for k in ("sim_cpu_seconds", "sim_seconds"):
        v = j.get(k)
        if isinstance(v, (int, float)) and v > 0:
            return float(v)
    return 1e-9


def replay(trailsim: str, trace: str, model: str, extra: list[str]) -> dict:
    cmd = [trailsim, "replay", trace, "--model", model, "--json", "--quiet", *extra]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({p.returncode}): {p.stderr.strip()[-400:]}")
    return json.loads(p.stdout)


def measure(trailsim: str, trace: str, seeds: int = 3) -> list[dict]:
    ref = replay(trailsim, trace, "cycle", [])
    head = ref.get("trace", {})
    base = {"trace": trace, "scene": Path(str(head.get("scene", "?"))).name, "ray_type": head.get("ray_type"),
            "method": head.get("method"), "rays": ref["rays"]}
    truth = ref["cycles_per_ray"]
    ref_secs = host_seconds(ref)
    runs = [("cycle", "reference", None, ref), ("functional", "default", None, replay(trailsim, trace, "functional", []))]
    for name, extra in SAMPLED_SETTINGS:
        for seed in range(1, seeds + 1):
            runs.append(("sampled", name, seed, replay(trailsim, trace, "sampled", [*extra, "--sample-seed", str(seed)])))
    rows = []
    for model, setting, seed, j in runs:
        secs = host_seconds(j)
        rows.append({**base, "model": model, "setting": setting, "seed": seed, "cycles_per_ray": j["cycles_per_ray"],
                     "reference_cycles_per_ray": truth, "rel_error": abs(j["cycles_per_ray"] - truth) / truth,
                     "signed_error": (j["cycles_per_ray"] - truth) / truth,
                     "error_bound": j.get("error_bound"), "rays_detailed": j.get("rays_detailed"),
                     "units": j.get("units"), "host_seconds": secs, "rays_per_second": ref["rays"] / secs,
                     "speedup_vs_cycle": ref_secs / secs})
        r = rows[-1]
        bound = f", bound {100 * r['error_bound']:.2f}%" if isinstance(r["error_bound"], (int, float)) else ""
        print(f"speed-accuracy: {base['scene']} {base['ray_type']} {model} {setting}"
              f"{'' if seed is None else f' seed {seed}'}: {r['cycles_per_ray']:.2f} cycles/ray, "
              f"error {100 * r['signed_error']:+.2f}%{bound}, {r['speedup_vs_cycle']:.1f}x the cycle model's speed",
              file=sys.stderr)
    return rows


def write_csv(path: Path, rows: list[dict]) -> None:
    """rows to PATH, all or nothing (files.replace_into)."""
    keys = list(rows[0].keys()) if rows else []

    def write(tmp):
        with open(tmp, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=keys)
            w.writeheader()
            w.writerows(rows)

    replace_into(path, write, shareable=True)


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="trailsim_analysis speed-accuracy", description=__doc__.splitlines()[0])
    ap.add_argument("traces", nargs="+", help="trace files (trailsim capture)")
    ap.add_argument("--out", default="speed-accuracy", help="output folder")
    ap.add_argument("--trailsim", help="trailsim binary")
    ap.add_argument("--seeds", type=int, default=3, help="sample seeds per sampled setting (default 3)")
    a = ap.parse_args(argv)
    if a.seeds < 1:
        ap.error("--seeds must be at least 1")
    trailsim = str(find_trailsim(a.trailsim))
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for t in a.traces:
        rows += measure(trailsim, t, a.seeds)
    write_csv(out / "speed_accuracy.csv", rows)
    write_csv(out / "speed_accuracy_summary.csv", charts.speed_accuracy_points(rows))
    atomic_write_json(out / "speed_accuracy.json", rows)
    png = charts.speed_accuracy_chart(rows, out / "speed_accuracy.png")
    print(out / "speed_accuracy.csv")
    print(out / "speed_accuracy_summary.csv")
    print(png)
    return 0
