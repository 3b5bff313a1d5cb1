"""Speed against accuracy of the unit models, measured in one run.

For each trace: the cycle model (the reference), the functional model, and
the sampled model at several sample sizes and target errors, each with
--seeds sample seeds (a sample's error is one draw; several show its spread)
and at each of --threads thread counts (its answer is the same at any count;
only its wall-clock time changes). Each run's host time is the model's CPU
time (`sim_cpu_seconds`, else `sim_seconds`): what its threads spent
simulating, summed, not process start-up, and not lowered by other jobs on a
loaded machine; its speed-up is the cycle model's CPU time over it. Beside it
the wall-clock speed-up: the cycle model's wall seconds (it runs on one
thread) over the run's `wall_seconds`. Its error is |cycles per ray - cycle
model's| / cycle model's. Writes into --out: speed_accuracy.csv and .json
(one row per run), speed_accuracy_summary.csv (one row per scene, ray type,
model and setting: mean and largest error, claimed bound, CPU speed-up,
wall-clock speed-up on one thread and on the most) and speed_accuracy.png
(one panel per scene and ray type).

    python -m trailsim_analysis speed-accuracy TRACE... [--out DIR] [--seeds N] [--threads 1,0]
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
# unit (2048 rays), warm-up, cache warming and bias probes (trailsim replay
# --help), more and more units; then shorter and longer units; then target
# errors, which add units until the bound the model claims is under them.
SAMPLED_SETTINGS = [
    ("units=16", ["--units", "16"]),
    ("units=32", ["--units", "32"]),
    ("units=64", ["--units", "64"]),
    ("units=128", ["--units", "128"]),
    ("units=128 of 1024 rays", ["--units", "128", "--unit-rays", "1024"]),
    # Fewer, longer units: the warm-up and cache warming of each is paid once.
    ("units=32 of 4096 rays", ["--units", "32", "--unit-rays", "4096"]),
    # From 32 units: a pilot of 16 rests on few degrees of freedom and its
    # bound is far above what more units give, so it asks for too many.
    ("target=2%", ["--target-error", "0.02", "--units", "16"]),
    ("target=1%", ["--target-error", "0.01", "--units", "32"]),
    # The long units' pilot, grown only where its bound is over 1%.
    ("target=1% of 4096 rays", ["--target-error", "0.01", "--units", "32", "--unit-rays", "4096"]),
]


def host_seconds(j: dict) -> float:
    """The model's CPU seconds (all its threads), else its wall seconds."""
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


def wall_seconds(j: dict) -> float:
    """The model's wall-clock seconds: `wall_seconds` (the sampled model),
    else `sim_seconds` (the cycle and functional models, on one thread)."""
    for k in ("wall_seconds", "sim_seconds"):
        v = j.get(k)
        if isinstance(v, (int, float)) and v > 0:
            return float(v)
    return 1e-9


def measure(trailsim: str, trace: str, seeds: int = 3, threads: tuple[int, ...] = (1, 0),
            settings: list[str] | None = None) -> list[dict]:
    """Rows for the cycle reference, the functional model and each sampled
    setting (all of SAMPLED_SETTINGS, or only those named in `settings`)."""
    ref = replay(trailsim, trace, "cycle", [])
    head = ref.get("trace", {})
    base = {"trace": trace, "scene": Path(str(head.get("scene", "?"))).name, "ray_type": head.get("ray_type"),
            "method": head.get("method"), "rays": ref["rays"]}
    truth = ref["cycles_per_ray"]
    ref_secs, ref_wall = host_seconds(ref), wall_seconds(ref)
    runs = [("cycle", "reference", None, ref), ("functional", "default", None, replay(trailsim, trace, "functional", []))]
    for name, extra in SAMPLED_SETTINGS:
        if settings is not None and name not in settings:
            continue
        for seed in range(1, seeds + 1):
            for t in threads:
                runs.append(("sampled", name, seed,
                             replay(trailsim, trace, "sampled", [*extra, "--sample-seed", str(seed), "--threads", str(t)])))
    rows = []
    for model, setting, seed, j in runs:
        secs, wall = host_seconds(j), wall_seconds(j)
        rows.append({**base, "model": model, "setting": setting, "seed": seed, "threads": j.get("threads", 1),
                     "cycles_per_ray": j["cycles_per_ray"],
                     "reference_cycles_per_ray": truth, "rel_error": abs(j["cycles_per_ray"] - truth) / truth,
                     "signed_error": (j["cycles_per_ray"] - truth) / truth,
                     "error_bound": j.get("error_bound"), "rays_detailed": j.get("rays_detailed"),
                     "units": j.get("units"), "host_seconds": secs, "rays_per_second": ref["rays"] / secs,
                     "speedup_vs_cycle": ref_secs / secs, "wall_seconds": wall,
                     "wall_rays_per_second": ref["rays"] / wall, "wall_speedup_vs_cycle": ref_wall / wall})
        r = rows[-1]
        bound = f", bound {100 * r['error_bound']:.2f}%" if isinstance(r["error_bound"], (int, float)) else ""
        print(f"speed-accuracy: {base['scene']} {base['ray_type']} {model} {setting}"
              f"{'' if seed is None else f' seed {seed}'} on {r['threads']} thread(s): {r['cycles_per_ray']:.2f} "
              f"cycles/ray, error {100 * r['signed_error']:+.2f}%{bound}, {r['speedup_vs_cycle']:.1f}x the cycle "
              f"model's speed in CPU time, {r['wall_speedup_vs_cycle']:.1f}x in wall-clock time", file=sys.stderr)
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
    ap.add_argument("--threads", default="1,0",
                    help="thread counts each sampled run is timed at, comma-separated (0: all cores; default 1,0)")
    ap.add_argument("--settings",
                    help="only these sampled settings, separated by semicolons (default all: "
                         + "; ".join(n for n, _ in SAMPLED_SETTINGS) + ")")
    a = ap.parse_args(argv)
    settings = None
    if a.settings:
        settings = [x.strip() for x in a.settings.split(";") if x.strip()]
        known = [n for n, _ in SAMPLED_SETTINGS]
        unknown = [x for x in settings if x not in known]
        if unknown:
            ap.error(f"--settings: unknown setting(s) {unknown}; known: {known}")
    if a.seeds < 1:
        ap.error("--seeds must be at least 1")
    try:
        threads = tuple(int(t) for t in a.threads.split(","))
    except ValueError:
        ap.error(f"--threads wants whole numbers separated by commas, got {a.threads!r}")
    if not threads or any(t < 0 for t in threads):
        ap.error(f"--threads wants whole numbers of 0 or more, got {a.threads!r}")
    trailsim = str(find_trailsim(a.trailsim))
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for t in a.traces:
        rows += measure(trailsim, t, a.seeds, threads, settings)
    write_csv(out / "speed_accuracy.csv", rows)
    write_csv(out / "speed_accuracy_summary.csv", charts.speed_accuracy_points(rows))
    atomic_write_json(out / "speed_accuracy.json", rows)
    png = charts.speed_accuracy_chart(rows, out / "speed_accuracy.png")
    print(out / "speed_accuracy.csv")
    print(out / "speed_accuracy_summary.csv")
    print(png)
    return 0
