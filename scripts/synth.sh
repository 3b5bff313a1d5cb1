#!/usr/bin/env bash
# scripts/synth.sh [--out DIR] [--widths "W ..."] [--jobs N] [--blocks "B ..."]
#
# Synthesizes the RTL blocks of rtl_model/rtl with Yosys (generic cells:
# `synth -flatten`, then `stat` and `ltp -noff`) at the trail widths the
# shared scenes need and at 64 bits, and writes one JSON per block and
# width (default DIR: out/synth; schema and conventions in README.md,
# "Synthesis"):
#   DIR/<block>_w<width>.json       the unit's logic, one of each per unit:
#                                   backtrack, hash_lookup, hash_slot (what
#                                   `trailsim replay --synth DIR` adds up)
#   DIR/more/<block>_w<width>.json  per-ray blocks (backtrack_ray, stack),
#                                   whole units at 32 slots (backtrack_unit,
#                                   hash_unit) and what other hash schemes
#                                   would cost (*_mix64, *_plain): not summed
# plus DIR/summary/summary.json and DIR/summary/summary.md over both (in a
# folder of their own: `replay --synth DIR` reads every DIR/*.json as a
# block). --blocks synthesizes only the blocks named (e.g. "backtrack
# hash_lookup hash_slot", the unit's); the default is every block.
#
# Widths: a tree of depth d needs a d-bit trail and a (d+1)-bit key; the
# depths come from `build/bin/trailsim info --json` on every scene in
# ../shared/scenes (--widths gives them instead; without scenes or the
# program, only 64 is synthesized and the script says so). A block that
# does not depend on the width (hash_slot, stack) is synthesized once and
# written at every width.
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
OUT="$ROOT/out/synth"
WIDTHS=""
BLOCKS=""
JOBS="$(nproc 2>/dev/null || echo 2)"
while [ $# -gt 0 ]; do
  case "$1" in
    --out) OUT="$2"; shift 2 ;;
    --widths) WIDTHS="$2"; shift 2 ;;
    --jobs) JOBS="$2"; shift 2 ;;
    --blocks) BLOCKS="$2"; shift 2 ;;
    -h|--help) sed -n '2,28p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "synth.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done
command -v yosys >/dev/null || { echo "synth.sh: yosys is not installed (scripts/deps.sh installs it)" >&2; exit 2; }
mkdir -p "$OUT"
OUT="$(cd "$OUT" && pwd)"
RTL="$ROOT/rtl_model/rtl"
SCENES="$ROOT/../shared/scenes"
TRAILSIM="$ROOT/build/bin/trailsim"

# The widths the shared scenes need, from their trees' depths.
if [ -z "$WIDTHS" ]; then
  if [ -x "$TRAILSIM" ] && [ -d "$SCENES" ]; then
    for f in "$SCENES"/*.glb; do
      d="$("$TRAILSIM" info "$f" --json 2>/dev/null | python3 -c 'import json,sys; print(json.load(sys.stdin)["bvh"]["depth"])')"
      echo "synth.sh: $(basename "$f"): tree depth $d, a $d-bit trail" >&2
      WIDTHS="$WIDTHS $d"
    done
  else
    echo "synth.sh: no $TRAILSIM or no $SCENES: synthesizing at 64 bits only (--widths gives others)" >&2
  fi
  WIDTHS="$WIDTHS 64"
fi
WIDTHS="$(for w in $WIDTHS; do echo "$w"; done | sort -n | uniq | tr '\n' ' ')"
echo "synth.sh: trail widths $WIDTHS" >&2

# One job: folder, block, width, top module, parameters ("-": none), sources.
jobs_file="$OUT/.jobs"
: > "$jobs_file"
add() {
  local b="${1#* }"
  b="${b%% *}"
  if [ -n "$BLOCKS" ] && [[ " $BLOCKS " != *" $b "* ]]; then return 0; fi
  echo "$*" >> "$jobs_file"
}
for w in $WIDTHS; do
  k=$(( w < 64 ? w + 1 : 64 ))
  add ". backtrack $w bt_step_top TW=$w,KW=$k bt_core.sv synth/bt_step_top.sv"
  add ". hash_lookup $w hash_lookup_top KW=$k mod_add.sv hash_pipe.sv hash_slot_calc.sv synth/hash_lookup_top.sv"
  add "more backtrack_ray $w bt_ray TW=$w,KW=$k,RW=32 bt_core.sv bt_regs_next.sv bt_ray.sv"
  add "more backtrack_unit $w bt_unit TW=$w,KW=$k,RW=32,SLOTS=32,LAT=1,MAXN=8,LANES=4 ts_fifo.sv bt_core.sv bt_regs_next.sv bt_unit.sv"
  add "more hash_unit $w hash_unit KW=$k,SLOTS=32,LAT=4 ts_fifo.sv mod_add.sv hash_pipe.sv hash_slot_calc.sv hash_unit.sv"
  add "more hash_lookup_mix64 $w hash_mix64_top KW=$k synth/hash_mix64_top.sv"
  add "more hash_lookup_plain $w hash_plain_top KW=$k mod_add.sv synth/hash_plain_top.sv"
done
# Width-free blocks: 32-bit table indices after the D read; the stack's
# entries are 32-bit node references (stack.onchip_entries 8).
add ". hash_slot 0 hash_slot_top - mod_add.sv hash_pipe.sv hash_slot_calc.sv synth/hash_lookup_top.sv"
add "more hash_slot_mix64 0 hash_mod_slot_top - synth/hash_mix64_top.sv"
add "more hash_slot_plain 0 hash_plain_slot_top - mod_add.sv synth/hash_plain_top.sv"
add "more stack 0 bt_stack N=8,RW=32 bt_stack.sv"
[ -s "$jobs_file" ] || {
  rm -f "$jobs_file"
  echo "synth.sh: --blocks \"$BLOCKS\" names no block (the blocks are listed in this script)" >&2
  exit 2
}

run_one() {
  local dir="$OUT/$1" block="$2" width="$3" top="$4" params="$5"
  shift 5
  mkdir -p "$dir"
  local srcs=""
  for s in "$@"; do srcs="$srcs $RTL/$s"; done
  local chp=""
  if [ "$params" != "-" ]; then
    IFS=',' read -ra kv <<< "$params"
    for p in "${kv[@]}"; do chp="$chp -set ${p%%=*} ${p#*=}"; done
    chp="chparam$chp $top; "
  fi
  local tag="${block}_w${width}"
  local log="$dir/$tag.log" net="$dir/$tag.netlist.json"
  local script="read_verilog -sv$srcs; ${chp}synth -flatten -top $top; stat; ltp -noff"
  if ! yosys -p "$script; write_json $net" > "$log" 2>&1; then
    echo "synth.sh: yosys failed on $block at width $width; see $log" >&2
    return 1
  fi
  # A width-free block (width 0) is written at every width.
  local widths="$width"
  [ "$width" = 0 ] && widths="$WIDTHS"
  for w in $widths; do
    python3 "$ROOT/scripts/synth_json.py" --log "$log" --netlist "$net" --block "$block" --width "$w" --top "$top" \
      --params "${params#-}" --script "$script" --width_free "$([ "$width" = 0 ] && echo 1 || echo 0)" \
      --out "$dir/${block}_w${w}.json"
  done
  rm -f "$net"
  echo "synth.sh: $block at ${width/#0/every} width: $dir/${block}_w*.json" >&2
}
export -f run_one
export RTL OUT ROOT WIDTHS
# Niced: synthesis is a background job on a shared machine.
xargs -r -P "$JOBS" -L 1 bash -c 'nice -n 19 bash -c "run_one $*"' _ < "$jobs_file"
rm -f "$jobs_file"
python3 "$ROOT/scripts/synth_json.py" --summary "$OUT"
echo "synth.sh: summary in $OUT/summary/summary.md and $OUT/summary/summary.json" >&2
