#!/usr/bin/env bash
# The GPU check, for a machine with an NVIDIA GPU (it cannot run without one).
# In under 8 minutes it:
#   1. builds trailsim for the GPU's architecture (build_gpu/);
#   2. runs the GPU tests (test_cuda_gpu, test_cuda_body);
#   3. for two scenes (the built-in default scene, and conference.glb from the
#      shared scene library when present, else the procedural "hairball"),
#      three ray types and the four methods: captures the same rays with
#      `trailsim capture --device cuda` and `--device cpu` and checks that the
#      event streams are the same (trailsim_trace_compare: SM ids and clocks
#      ignored); runs trailsim_cuda_bench, which checks the GPU capture
#      against the host capture in memory and times the NullHooks kernel
#      (rays per second, cudaEvent timing);
#   4. writes a JSON summary to $OUT/gpu_check.json (./gpu_check.json when OUT
#      is unset), with regs.json beside it.
# Exit code 0 when every check passed, 1 when one failed, 2 when it could not
# run (no GPU, build failed).
#
# Environment (all optional):
#   TRAILSIM_GPU_ARCH   CUDA architecture, e.g. 90 (default: from nvidia-smi, else native)
#   TRAILSIM_GPU_BUILD  build folder (default: build_gpu)
#   TRAILSIM_GPU_SCENE2 second scene (default: conference.glb if found, else hairball)
#   TRAILSIM_GPU_WIDTH / TRAILSIM_GPU_HEIGHT  image size of each batch (default 256 x 192)
#   TRAILSIM_GPU_BUDGET seconds after which remaining runs are skipped (default 420)
set -euo pipefail

cd "$(dirname "$0")/.."
ROOT=$(pwd)
OUT_DIR=${OUT:-$ROOT}
mkdir -p "$OUT_DIR"
SUMMARY="$OUT_DIR/gpu_check.json"
BUILD=${TRAILSIM_GPU_BUILD:-build_gpu}
[[ "$BUILD" == /* ]] || BUILD="$ROOT/$BUILD"
W=${TRAILSIM_GPU_WIDTH:-256}
H=${TRAILSIM_GPU_HEIGHT:-192}
BUDGET=${TRAILSIM_GPU_BUDGET:-420}
JOBS=$(nproc 2>/dev/null || echo 4)
WORK=$(mktemp -d "${TMPDIR:-/tmp}/trailsim_gpu_check.XXXXXX")
trap 'rm -rf "$WORK"' EXIT
SECONDS=0

log() { echo "gpu_check [${SECONDS}s]: $*" >&2; }

# JSON string of $1 (quotes, backslashes, control characters escaped; at most 2000 characters).
jstr() {
  local s=${1:0:2000}
  s=${s//\\/\\\\}
  s=${s//\"/\\\"}
  s=${s//$'\n'/\\n}
  s=${s//$'\r'/}
  s=${s//$'\t'/ }
  printf '"%s"' "$s"
}

# A file's content when it holds one JSON value, else null.
jfile() {
  if [[ -s "$1" ]] && head -c1 "$1" | grep -q '[{[]'; then cat "$1"; else printf 'null'; fi
}

STATUS=ok        # ok | failed | error
ERROR=""
RUNS=()
TESTS=()
DEVICE_JSON=null
ARCH=""

write_summary() {
  {
    printf '{\n  "status": %s,\n' "$(jstr "$STATUS")"
    printf '  "error": %s,\n' "$(jstr "$ERROR")"
    printf '  "seconds": %s,\n' "$SECONDS"
    printf '  "arch": %s,\n' "$(jstr "$ARCH")"
    printf '  "width": %s, "height": %s,\n' "$W" "$H"
    printf '  "nvidia_smi": %s,\n' "$DEVICE_JSON"
    printf '  "regs": %s,\n' "$(jfile "$WORK/regs_cmd.json")"
    printf '  "tests": [%s],\n' "$(IFS=,; echo "${TESTS[*]:-}")"
    printf '  "runs": [\n'
    local i
    for i in "${!RUNS[@]}"; do
      [[ $i -gt 0 ]] && printf ',\n'
      printf '    %s' "${RUNS[$i]}"
    done
    printf '\n  ]\n}\n'
  } >"$SUMMARY.tmp"
  mv "$SUMMARY.tmp" "$SUMMARY"
  log "summary: $SUMMARY (status $STATUS)"
}

fail_hard() {
  STATUS=error
  ERROR=$1
  log "ERROR: $1"
  write_summary
  exit 2
}

# --- 0. The device.
if command -v nvidia-smi >/dev/null 2>&1; then
  if smi=$(timeout 30 nvidia-smi --query-gpu=name,compute_cap,driver_version,memory.total --format=csv,noheader 2>&1); then
    DEVICE_JSON=$(jstr "$smi")
    log "device: $smi"
    ARCH=${TRAILSIM_GPU_ARCH:-$(echo "$smi" | head -1 | awk -F', ' '{print $2}' | tr -d '.')}
  else
    fail_hard "nvidia-smi failed: $smi"
  fi
fi
ARCH=${TRAILSIM_GPU_ARCH:-${ARCH:-native}}
[[ "$ARCH" =~ ^([0-9]+|native)$ ]] || ARCH=native

# --- 1. Build.
log "configure (CUDA architecture $ARCH) into $BUILD"
if ! timeout 180 cmake -S "$ROOT" -B "$BUILD" -DCMAKE_BUILD_TYPE=Release -DTRAILSIM_CUDA=ON \
    -DTRAILSIM_CUDA_ARCHITECTURES="$ARCH" -DTRAILSIM_BENCH=OFF >"$WORK/configure.log" 2>&1; then
  fail_hard "cmake configure failed: $(tail -c 1500 "$WORK/configure.log")"
fi
grep -q "nvcc not found" "$WORK/configure.log" && fail_hard "cmake did not find nvcc: no CUDA build possible"
log "build"
TARGETS=(trailsim trailsim_trace_compare trailsim_cuda_bench)
for t in test_cuda_gpu test_cuda_body; do
  [[ -f "$ROOT/tests/$t.cpp" ]] && TARGETS+=("$t")
done
rc=0
timeout 360 cmake --build "$BUILD" -j "$JOBS" --target "${TARGETS[@]}" >"$WORK/build.log" 2>&1 || rc=$?
if [[ $rc -eq 124 ]]; then
  fail_hard "build timed out after 360 s: $(tail -c 500 "$WORK/build.log")"
elif [[ $rc -ne 0 ]]; then
  fail_hard "build failed: $( (grep -m5 -E 'error|Error' "$WORK/build.log" || tail -c 1000 "$WORK/build.log") | head -c 1500)"
fi
BIN="$BUILD/bin"
[[ -f "$BUILD/cuda/regs.json" ]] && cp "$BUILD/cuda/regs.json" "$OUT_DIR/regs.json"
log "built in ${SECONDS}s"

# --- 2. GPU tests (first: quick, and they say most when something is off).
for t in test_cuda_gpu test_cuda_body; do
  exe="$BUILD/tests/$t"
  [[ -x "$exe" ]] || continue
  log "$t"
  if timeout 90 "$exe" --gtest_brief=1 >"$WORK/$t.log" 2>&1; then ok=true; else ok=false; STATUS=failed; fi
  # A GPU test skipped on a GPU machine means the build or the device is off.
  if grep -q 'SKIPPED' "$WORK/$t.log"; then skipped=true; else skipped=false; fi
  [[ $t == test_cuda_gpu ]] && $skipped && STATUS=failed
  TESTS+=("{\"name\": \"$t\", \"passed\": $ok, \"skipped_some\": $skipped, \"tail\": $(jstr "$(tail -c 1500 "$WORK/$t.log")")}")
done

# --- 3. Scenes.
SCENE2=${TRAILSIM_GPU_SCENE2:-}
if [[ -z "$SCENE2" ]]; then
  for c in "$ROOT/shared/scenes/conference.glb" "$ROOT/../shared/scenes/conference.glb" \
           /work/shared/scenes/conference.glb; do
    if [[ -f "$c" ]]; then SCENE2=$c; break; fi
  done
  SCENE2=${SCENE2:-hairball}
fi
SCENES=(default "$SCENE2")
log "scenes: ${SCENES[*]}"
timeout 120 "$BIN/trailsim" regs default --json >"$WORK/regs_cmd.json" 2>"$WORK/regs_cmd.err" ||
  log "trailsim regs failed: $(tail -c 300 "$WORK/regs_cmd.err")"

# --- 4. Captures, comparisons and timings.
n=0
for scene in "${SCENES[@]}"; do
  for rays in primary shadow diffuse; do
    for method in stack restart parent hash; do
      n=$((n + 1))
      common=("$scene" --rays "$rays" --method "$method" --width "$W" --height "$H")
      obj="{\"scene\": $(jstr "$scene"), \"rays\": \"$rays\", \"method\": \"$method\""
      if [[ $SECONDS -ge $BUDGET ]]; then
        RUNS+=("$obj, \"skipped\": \"time budget of ${BUDGET}s spent\"}")
        STATUS=failed
        continue
      fi
      log "$scene $rays $method"
      gpu_ok=false cpu_ok=false same=null
      if timeout 90 "$BIN/trailsim" capture "${common[@]}" --device cuda -o "$WORK/gpu.trace" --json \
          >"$WORK/gpu_capture.json" 2>"$WORK/gpu_capture.err"; then
        gpu_ok=true
      fi
      if timeout 90 "$BIN/trailsim" capture "${common[@]}" --device cpu -o "$WORK/cpu.trace" --json \
          >"$WORK/cpu_capture.json" 2>"$WORK/cpu_capture.err"; then
        cpu_ok=true
      fi
      : >"$WORK/compare.json"
      if $gpu_ok && $cpu_ok; then
        if timeout 60 "$BIN/trailsim_trace_compare" "$WORK/gpu.trace" "$WORK/cpu.trace" --json \
            >"$WORK/compare.json" 2>"$WORK/compare.err"; then
          same=true
        else
          same=false
        fi
      fi
      bench_ok=false
      if timeout 90 "$BIN/trailsim_cuda_bench" "${common[@]}" --min-seconds 0.2 \
          >"$WORK/bench.json" 2>"$WORK/bench.err"; then
        bench_ok=true
      fi
      # A check fails when the traces differ, when the bench finds a difference
      # or errs, or when a capture errs for another reason than the GPU
      # capture not being wired into `trailsim capture` yet.
      gpu_err=$(grep -m1 'error' "$WORK/gpu_capture.err" || true)
      [[ "$same" == false ]] && STATUS=failed
      $bench_ok || STATUS=failed
      $cpu_ok || STATUS=failed
      if ! $gpu_ok && ! grep -q 'not wired\|without the GPU capture' "$WORK/gpu_capture.err"; then STATUS=failed; fi
      obj+=", \"gpu_capture_ok\": $gpu_ok, \"gpu_capture_error\": $(jstr "$gpu_err")"
      obj+=", \"gpu_capture\": $(jfile "$WORK/gpu_capture.json")"
      obj+=", \"cpu_capture_ok\": $cpu_ok, \"cpu_capture_error\": $(jstr "$(grep -m1 error "$WORK/cpu_capture.err" || true)")"
      obj+=", \"traces_same\": $same, \"compare\": $(jfile "$WORK/compare.json")"
      obj+=", \"bench_ok\": $bench_ok, \"bench_error\": $(jstr "$(grep -m1 error "$WORK/bench.err" || true)")"
      obj+=", \"bench\": $(jfile "$WORK/bench.json")}"
      RUNS+=("$obj")
      rm -f "$WORK/gpu.trace" "$WORK/cpu.trace"
    done
  done
done

write_summary
[[ "$STATUS" == ok ]] && exit 0 || exit 1
