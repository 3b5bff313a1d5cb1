"""Speed against accuracy of the unit models, measured in one run.

For each trace: the cycle model (the reference), the functional model, and
the sampled model at several sample sizes and target errors. Each point's
host time is the model's own `sim_seconds` (what it spent simulating, not
process start-up); its error is |cycles per ray - cycle model's| / cycle
model's. Writes speed_accuracy.csv, speed_accuracy.json and
speed_accuracy.png into --out.

    python -m trailsim_analysis speed-accuracy TRACE... [--out DIR]
"""
from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
from pathlib import Path

from trailsim_analysis import charts
from trailsim_analysis.main_job import find_trailsim

# (setting name, extra replay arguments) of the sampled model: its default
# unit, warm-up and cache warming (trailsim replay --help), more and more units.
SAMPLED_SETTINGS = [
    ("units=8", ["--units", "8"]),
    ("units=32", ["--units", "32"]),
    ("units=128", ["--units", "128"]),
    ("units=512", ["--units", "512"]),
    ("target=5%", ["--target-error", "0.05", "--units", "8"]),
    ("target=2%", ["--target-error", "0.02", "--units", "8"]),
    ("target=1%", ["--target-error", "0.01", "--units", "8"]),
]


def replay(trailsim: str, trace: str, model: str, extra: list[str]) -> dict:
    cmd = [trailsim, "replay", trace, "--model", model, "--json", "--quiet", *extra]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({p.returncode}): {p.stderr.strip()[-400:]}")
    return json.loads(p.stdout)


def measure(trailsim: str, trace: str) -> list[dict]:
    ref = replay(trailsim, trace, "cycle", [])
    head = ref.get("trace", {})
    base = {"trace": trace, "scene": Path(str(head.get("scene", "?"))).name, "ray_type": head.get("ray_type"),
            "method": head.get("method"), "rays": ref["rays"]}
    truth = ref["cycles_per_ray"]
    runs = [("cycle", "reference", ref), ("functional", "default", replay(trailsim, trace, "functional", []))]
    for name, extra in SAMPLED_SETTINGS:
        runs.append(("sampled", name, replay(trailsim, trace, "sampled", extra)))
    rows = []
    for model, setting, j in runs:
        secs = max(float(j.get("sim_seconds", 0.0)), 1e-9)
        rows.append({**base, "model": model, "setting": setting, "cycles_per_ray": j["cycles_per_ray"],
                     "reference_cycles_per_ray": truth, "rel_error": abs(j["cycles_per_ray"] - truth) / truth,
                     "error_bound": j.get("error_bound"), "rays_detailed": j.get("rays_detailed"),
                     "sim_seconds": secs, "rays_per_second": ref["rays"] / secs,
                     "speedup_vs_cycle": float(ref.get("sim_seconds", secs)) / secs})
        print(f"speed-accuracy: {base['scene']} {base['ray_type']} {model} {setting}: "
              f"{rows[-1]['cycles_per_ray']:.2f} cycles/ray, error {100 * rows[-1]['rel_error']:.2f}%, "
              f"{rows[-1]['speedup_vs_cycle']:.1f}x the cycle model's speed", file=sys.stderr)
    return rows


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="trailsim_analysis speed-accuracy", description=__doc__.splitlines()[0])
    ap.add_argument("traces", nargs="+", help="trace files (trailsim capture)")
    ap.add_argument("--out", default="speed-accuracy", help="output folder")
    ap.add_argument("--trailsim", help="trailsim binary")
    a = ap.parse_args(argv)
    trailsim = str(find_trailsim(a.trailsim))
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for t in a.traces:
        rows += measure(trailsim, t)
    keys = list(rows[0].keys())
    tmp = out / ".speed_accuracy.csv.tmp"
    with open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    tmp.replace(out / "speed_accuracy.csv")
    tmpj = out / ".speed_accuracy.json.tmp"
    tmpj.write_text(json.dumps(rows, indent=1))
    tmpj.replace(out / "speed_accuracy.json")
    png = charts.speed_accuracy_chart(rows, out / "speed_accuracy.png")
    print(out / "speed_accuracy.csv")
    print(png)
    return 0
