#!/usr/bin/env bash
# Every scene, every view: `trailsim check --method all --json` (every method
# and block combination against Embree) for primary, shadow and diffuse rays
# on every scene file in the scene folder, with the automatic camera (view
# auto: the scene's own glTF camera where it has one, else framed from the
# bounds) and, where the scene has its own, three_quarter (framed from the
# bounds) too. One JSON
# per run in OUT; then OUT/totals.md and OUT/totals.json, a row per run and
# the totals: mismatches, rays where exact arithmetic shows Embree wrong, and
# exact ties. A run whose JSON is already there is not run again, so an
# interrupted sweep goes on where it stopped.
#
# Heavy (at 1024x768, 36 configurations per run): on a shared machine run it
# niced and in the background, e.g.
#   nice -n 19 scripts/check_every_scene.sh --out out/every_scene > out/every_scene.log 2>&1 &
set -euo pipefail
cd "$(dirname "$0")/.."

width=1024
height=768
scenes=../shared/scenes
out=out/every_scene
bin=build/bin/trailsim
threads=0
usage() {
  echo "usage: scripts/check_every_scene.sh [--width W] [--height H] [--scenes DIR] [--out DIR] [--trailsim BIN] [--threads N]"
}
while [ $# -gt 0 ]; do
  case "$1" in
    --width) width="$2"; shift 2 ;;
    --height) height="$2"; shift 2 ;;
    --scenes) scenes="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --trailsim) bin="$2"; shift 2 ;;
    --threads) threads="$2"; shift 2 ;;
    -h|--help) usage; exit 0 ;;
    *) echo "check_every_scene.sh: unknown argument '$1'" >&2; usage >&2; exit 2 ;;
  esac
done
[ -x "$bin" ] || { echo "check_every_scene.sh: $bin is not built (cmake --build build)" >&2; exit 2; }
[ -d "$scenes" ] || { echo "check_every_scene.sh: scene folder $scenes does not exist" >&2; exit 2; }
mkdir -p "$out"

shopt -s nullglob
files=("$scenes"/*.glb "$scenes"/*.gltf "$scenes"/*.obj)
[ ${#files[@]} -gt 0 ] || { echo "check_every_scene.sh: no .glb, .gltf or .obj in $scenes" >&2; exit 2; }
for f in "${files[@]}"; do
  name=$(basename "$f")
  cams=auto
  has=$("$bin" info "$f" --json 2>/dev/null | python3 -c 'import json,sys; print(int(json.load(sys.stdin)["scene"]["has_camera"]))') ||
    { echo "check_every_scene.sh: trailsim info $f failed" >&2; exit 2; }
  # With its own camera, auto is that camera: three_quarter is then the one
  # framed from the bounds.
  if [ "$has" = 1 ]; then cams="auto three_quarter"; fi
  for cam in $cams; do
    for rays in primary shadow diffuse; do
      j="$out/${name}-${cam}-${rays}.json"
      [ -s "$j" ] && continue
      echo "check_every_scene.sh: $name, camera $cam, $rays rays, ${width}x${height}" >&2
      rc=0
      "$bin" check "$f" --method all --rays "$rays" --width "$width" --height "$height" --camera "$cam" \
        --threads "$threads" --json > "$j.tmp" 2> "$out/${name}-${cam}-${rays}.log" || rc=$?
      # 1 is a check with mismatches (the JSON says which); anything else failed.
      if [ "$rc" -ne 0 ] && [ "$rc" -ne 1 ]; then
        echo "check_every_scene.sh: $name $cam $rays failed with exit $rc (see its .log)" >&2
        rm -f "$j.tmp"
        continue
      fi
      mv "$j.tmp" "$j"
    done
  done
done

python3 - "$out" <<'EOF'
import glob, json, os, sys
out = sys.argv[1]
rows = []
for path in sorted(glob.glob(os.path.join(out, "*.json"))):
    if os.path.basename(path) == "totals.json":
        continue
    with open(path) as f:
        j = json.load(f)
    res = [r for r in j["results"] if "refused" not in r]
    scene = os.path.basename(j["scene"]["name"])
    cam = os.path.basename(path)[len(scene) + 1:].split("-")[0]
    rows.append({
        "scene": scene, "camera": cam, "rays": j["ray_type"], "rays_per_config": j["rays"],
        "configs": len(res), "refused": len(j["results"]) - len(res),
        "mismatches": sum(r["mismatches"] for r in res),
        "embree_wrong": sum(r["embree_missed_confirmed_hits"] for r in res),
        "ties": sum(r["equal_t_ties_other_surface"] for r in res),
        "examples": [e for r in res for e in r["mismatch_examples"]][:3],
    })
keys = ["configs", "refused", "mismatches", "embree_wrong", "ties"]
total = {k: sum(r[k] for r in rows) for k in keys}
total["rays_checked"] = sum(r["rays_per_config"] * r["configs"] for r in rows)
with open(os.path.join(out, "totals.json"), "w") as f:
    json.dump({"runs": rows, "total": total}, f, indent=1)
lines = ["| scene | camera | rays | rays per config | configs | mismatches | Embree wrong (exact) | exact ties |",
         "|---|---|---|---:|---:|---:|---:|---:|"]
for r in rows:
    lines.append(f"| {r['scene']} | {r['camera']} | {r['rays']} | {r['rays_per_config']:,} | {r['configs']} | "
                 f"{r['mismatches']} | {r['embree_wrong']} | {r['ties']} |")
lines.append(f"| **total** ({len(rows)} runs) | | | {total['rays_checked']:,} checked | {total['configs']} | "
             f"{total['mismatches']} | {total['embree_wrong']} | {total['ties']} |")
text = "\n".join(lines) + "\n"
with open(os.path.join(out, "totals.md"), "w") as f:
    f.write(text)
print(text, end="")
for r in rows:
    for e in r["examples"]:
        print(f"{r['scene']} {r['camera']} {r['rays']}: {e}")
EOF
