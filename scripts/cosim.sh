#!/usr/bin/env bash
# scripts/cosim.sh [--out DIR] [--width W] [--height H] SCENE[@CAMERA] ...
#
# Co-simulation on real traces (issue 18): for each scene, each ray type
# (primary, shadow, diffuse) and each of the hash method with the default
# blocks, the hash method with all blocks and the stack baseline, captures a
# trace with `trailsim capture`, replays it through the cycle model with the
# C++ backtrack and hash units and with the RTL ones (`--set
# backtrack.impl=rtl`), and compares every statistic but the host's. Writes
# DIR/cosim.json and DIR/cosim.md (default DIR: out/cosim; traces and
# replays under DIR/runs): cycles per ray of both, whether every statistic
# is identical, and each replay's CPU seconds and simulated node visits per
# CPU second. Exits 1 when any pair differs. CAMERA is the ten numbers
# `--camera` takes. For timings, run it alone: flock -x /work/.bench.lock ...
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
OUT="$ROOT/out/cosim"
W=256
H=192
SCENES=()
while [ $# -gt 0 ]; do
  case "$1" in
    --out) OUT="$2"; shift 2 ;;
    --width) W="$2"; shift 2 ;;
    --height) H="$2"; shift 2 ;;
    -h|--help) sed -n '2,16p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    -*) echo "cosim.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
    *) SCENES+=("$1"); shift ;;
  esac
done
[ ${#SCENES[@]} -gt 0 ] || { echo "cosim.sh: give at least one SCENE (see --help)" >&2; exit 2; }
TRAILSIM="$ROOT/build/bin/trailsim"
[ -x "$TRAILSIM" ] || { echo "cosim.sh: $TRAILSIM is not built (scripts/build.sh)" >&2; exit 2; }
mkdir -p "$OUT/runs"
rows="$OUT/runs/rows.jsonl"
: > "$rows"
for spec in "${SCENES[@]}"; do
  scene="${spec%%@*}"
  camera=""
  [ "$spec" != "$scene" ] && camera="${spec#*@}"
  name="$(basename "$scene")"
  name="${name%.*}"
  for rays in primary shadow diffuse; do
    for c in hash hash-all stack; do
      case "$c" in
        hash) args=(--method hash --blocks uncle,grand_uncle,postponed) ;;
        hash-all) args=(--method hash --blocks all) ;;
        stack) args=(--method stack) ;;
      esac
      base="$OUT/runs/$name-$rays-$c"
      cam=()
      [ -n "$camera" ] && cam=(--camera "$camera")
      "$TRAILSIM" capture "$scene" -o "$base.trace" --rays "$rays" --width "$W" --height "$H" "${cam[@]}" \
        "${args[@]}" --json > "$base.capture.json"
      "$TRAILSIM" replay "$base.trace" --model cycle --json --quiet > "$base.model.json"
      "$TRAILSIM" replay "$base.trace" --model cycle --json --quiet --scene "$scene" --set backtrack.impl=rtl \
        > "$base.rtl.json"
      python3 - "$name" "$rays" "$c" "$base.model.json" "$base.rtl.json" >> "$rows" <<'EOF'
import json, sys
name, rays, case, mf, rf = sys.argv[1:]
m, r = json.load(open(mf)), json.load(open(rf))
def unit(j):
    j = dict(j)
    for k in ("sim_seconds", "sim_cpu_seconds", "node_visits_per_second", "host", "trace"):
        j.pop(k, None)
    j["config"] = {k: v for k, v in j["config"].items() if k != "backtrack"}
    return j
def flat(j, p=""):
    if isinstance(j, dict):
        out = {}
        for k, v in j.items():
            out.update(flat(v, p + "/" + k))
        return out
    return {p: j}
fm, fr = flat(unit(m)), flat(unit(r))
diff = sorted(k for k in set(fm) | set(fr) if fm.get(k) != fr.get(k))
print(json.dumps({"scene": name, "rays": rays, "case": case, "ray_count": m["rays"],
                  "cycles_per_ray_model": m["cycles_per_ray"], "cycles_per_ray_rtl": r["cycles_per_ray"],
                  "statistics": len(fm), "differing": diff,
                  "model_cpu_s": m["sim_cpu_seconds"], "rtl_cpu_s": r["sim_cpu_seconds"],
                  "model_visits_per_s": m["node_visits_per_second"], "rtl_visits_per_s": r["node_visits_per_second"]}))
EOF
      echo "cosim.sh: $name $rays $c done" >&2
    done
  done
done
python3 - "$rows" "$OUT" <<'EOF'
import json, os, sys
rows = [json.loads(l) for l in open(sys.argv[1])]
out = sys.argv[2]
lines = ["| scene | rays | case | rays | cycles/ray, model | cycles/ray, RTL | statistics identical | model CPU s | RTL CPU s | model visits/s | RTL visits/s | RTL slower |",
         "|---|---|---|---:|---:|---:|---|---:|---:|---:|---:|---:|"]
for r in rows:
    same = "all {}".format(r["statistics"]) if not r["differing"] else "NO: " + ", ".join(r["differing"][:5])
    lines.append(f"| {r['scene']} | {r['rays']} | {r['case']} | {r['ray_count']} | {r['cycles_per_ray_model']:.4f} | "
                 f"{r['cycles_per_ray_rtl']:.4f} | {same} | {r['model_cpu_s']:.3f} | {r['rtl_cpu_s']:.3f} | "
                 f"{r['model_visits_per_s']:.3g} | {r['rtl_visits_per_s']:.3g} | {r['rtl_cpu_s'] / r['model_cpu_s']:.1f}x |")
for name, text in (("cosim.json", json.dumps(rows, indent=1) + "\n"), ("cosim.md", "\n".join(lines) + "\n")):
    tmp = os.path.join(out, name + ".tmp")
    open(tmp, "w").write(text)
    os.replace(tmp, os.path.join(out, name))
print("\n".join(lines))
sys.exit(1 if any(r["differing"] for r in rows) else 0)
EOF
