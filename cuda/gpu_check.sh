#!/usr/bin/env bash
# The GPU check (issue 22), for a machine with an NVIDIA GPU. One run, meant
# to finish in under 8 minutes, that:
#   1. builds trailsim for the GPU's own architecture (build_gpu/);
#   2. runs the GPU tests (test_cuda_gpu, test_cuda_body);
#   3. records the ptxas registers, spills and stack frame of every kernel for
#      that architecture (`trailsim regs --json`);
#   4. times the NullHooks kernels (stack, restart, parent, hash with the
#      default blocks) on primary, shadow and diffuse rays at 1024x768 on
#      armadillo, conference (camera inside), dragon and buddha: one untimed
#      warm-up launch, then 3 timed launches, best and mean (cudaEvent timing).
#      Each of those runs also checks the GPU capture of the same rays against
#      the host capture, ray by ray and event by event (trailsim_cuda_bench);
#   5. checks host against GPU trace files: `trailsim capture --device cuda`
#      and `--device cpu` of the same rays, compared by trailsim_trace_compare
#      (SM ids and clocks ignored), every method and ray type, on conference
#      (camera inside) and armadillo at 256x192;
#   6. writes everything into one JSON, $OUT/gpu_check.json (./gpu_check.json
#      when OUT is unset), with the GPU's name, driver and CUDA version and
#      the commit it ran at. Commit it under cuda/results/ and
#      scripts/paper_table.sh shows its rays per second beside the model.
# Steps 4 and 5 stop when the time budget is spent; what was skipped says so.
#
# Usage: cuda/gpu_check.sh          run it (exit 0 all passed, 1 a check
#                                   failed, 2 it could not run: no GPU, build)
#        cuda/gpu_check.sh --plan   print the runs it would make as JSON and
#                                   exit; needs no GPU (a ctest checks it)
#
# Environment (all optional):
#   TRAILSIM_GPU_ARCH    CUDA architecture, e.g. 90 (default: from nvidia-smi, else native)
#   TRAILSIM_GPU_BUILD   build folder (default: build_gpu)
#   TRAILSIM_SCENES_DIR  the scene library (default: ../shared/scenes beside the checkout)
#   TRAILSIM_COMMIT      the commit to record when git cannot tell (a copied tree)
#   TRAILSIM_GPU_BUDGET  seconds after which remaining runs are skipped (default 450)
#   TRAILSIM_GPU_TIMING_SIZE  WxH of the timing runs (default 1024x768)
#   TRAILSIM_GPU_TRACE_SIZE   WxH of the trace-file checks (default 256x192)
set -euo pipefail

cd "$(dirname "$0")/.."
ROOT=$(pwd)
PLAN_ONLY=false
case "${1:-}" in
  --plan) PLAN_ONLY=true ;;
  "") ;;
  -h|--help) sed -n '2,40p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
  *) echo "gpu_check: unknown option '$1' (use --plan or nothing; --help)" >&2; exit 2 ;;
esac

OUT_DIR=${OUT:-$ROOT}
SUMMARY="$OUT_DIR/gpu_check.json"
BUILD=${TRAILSIM_GPU_BUILD:-build_gpu}
[[ "$BUILD" == /* ]] || BUILD="$ROOT/$BUILD"
BUDGET=${TRAILSIM_GPU_BUDGET:-450}
TIMING_SIZE=${TRAILSIM_GPU_TIMING_SIZE:-1024x768}
TRACE_SIZE=${TRAILSIM_GPU_TRACE_SIZE:-256x192}
for s in "$TIMING_SIZE" "$TRACE_SIZE"; do
  [[ "$s" =~ ^[0-9]+x[0-9]+$ ]] || { echo "gpu_check: image size '$s' is not WxH" >&2; exit 2; }
done
SCENES_DIR=${TRAILSIM_SCENES_DIR:-}
if [[ -z "$SCENES_DIR" ]]; then
  for c in "$ROOT/../shared/scenes" "$ROOT/shared/scenes" /work/shared/scenes; do
    if [[ -d "$c" ]]; then SCENES_DIR=$(cd "$c" && pwd); break; fi
  done
fi
JOBS=$(nproc 2>/dev/null || echo 4)
SECONDS=0

# The camera inside the conference room (DESIGN.md's measurements use it).
CONFERENCE_INSIDE="0,300,0,1000,200,300,0,1,0,60"
METHODS=(stack restart parent hash)
RAY_TYPES=(primary shadow diffuse)
# Timing scenes: the paper's (Binder and Keller 2016) that the library has.
TIMING_SCENES=(armadillo conference dragon buddha)
TRACE_SCENES=(conference armadillo)

scene_path() { echo "${SCENES_DIR:-/nonexistent}/$1.glb"; }
scene_camera() { [[ $1 == conference ]] && echo "$CONFERENCE_INSIDE" || echo auto; }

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

join_json() { local IFS=,; echo "$*"; }

# --- The plan: what step 4 and step 5 will run.
plan_json() {
  local t=() f=() s r m
  for s in "${TIMING_SCENES[@]}"; do
    t+=("{\"scene\": \"$s\", \"path\": $(jstr "$(scene_path "$s")"), \"camera\": \"$(scene_camera "$s")\", \"size\": \"$TIMING_SIZE\", \"methods\": \"${METHODS[*]}\", \"ray_types\": \"${RAY_TYPES[*]}\", \"warmup_launches\": 1, \"timed_launches\": 3}")
  done
  for s in "${TRACE_SCENES[@]}"; do
    for r in "${RAY_TYPES[@]}"; do
      for m in "${METHODS[@]}"; do
        f+=("{\"scene\": \"$s\", \"camera\": \"$(scene_camera "$s")\", \"size\": \"$TRACE_SIZE\", \"ray_type\": \"$r\", \"method\": \"$m\"}")
      done
    done
  done
  printf '{"timing": [%s], "trace_files": [%s], "budget_seconds": %s}' "$(join_json "${t[@]}")" \
    "$(join_json "${f[@]}")" "$BUDGET"
}

if $PLAN_ONLY; then
  plan_json
  echo
  exit 0
fi

mkdir -p "$OUT_DIR"
WORK=$(mktemp -d "${TMPDIR:-/tmp}/trailsim_gpu_check.XXXXXX")
trap 'rm -rf "$WORK"' EXIT

STATUS=ok        # ok | failed | error
ERROR=""
TESTS=()
TIMING=()
TRACES=()
DEVICE_JSON=null
ARCH=""
COMMIT=${TRAILSIM_COMMIT:-}
if [[ -z "$COMMIT" ]] && git -C "$ROOT" rev-parse HEAD >/dev/null 2>&1; then
  COMMIT=$(git -C "$ROOT" rev-parse HEAD)
  git -C "$ROOT" diff --quiet HEAD 2>/dev/null || COMMIT="$COMMIT (with uncommitted changes)"
fi

write_summary() {
  {
    printf '{\n  "format": "trailsim-gpu-check", "version": 2,\n'
    printf '  "status": %s,\n' "$(jstr "$STATUS")"
    printf '  "error": %s,\n' "$(jstr "$ERROR")"
    printf '  "commit": %s,\n' "$(jstr "$COMMIT")"
    printf '  "date": %s,\n' "$(jstr "$(date -u +%Y-%m-%dT%H:%M:%SZ)")"
    printf '  "seconds": %s,\n' "$SECONDS"
    printf '  "arch": %s,\n' "$(jstr "$ARCH")"
    printf '  "nvidia_smi": %s,\n' "$DEVICE_JSON"
    printf '  "nvcc": %s,\n' "$(jstr "$(nvcc --version 2>/dev/null | tail -2 | tr '\n' ' ')")"
    printf '  "plan": %s,\n' "$(plan_json)"
    printf '  "regs": %s,\n' "$(jfile "$WORK/regs_cmd.json")"
    printf '  "tests": [%s],\n' "$(join_json "${TESTS[@]}")"
    printf '  "timing": [%s],\n' "$(join_json "${TIMING[@]}")"
    printf '  "trace_files": [%s]\n}\n' "$(join_json "${TRACES[@]}")"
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

# --- 0. The device: refused at once where there is none (no build for nothing).
if ! command -v nvidia-smi >/dev/null 2>&1; then
  fail_hard "no NVIDIA GPU here: nvidia-smi is not installed (run this on a machine with an NVIDIA GPU and driver)"
fi
if ! smi=$(timeout 30 nvidia-smi --query-gpu=name,compute_cap,driver_version,memory.total,clocks.max.sm \
    --format=csv,noheader 2>&1); then
  fail_hard "nvidia-smi failed: $smi"
fi
DEVICE_JSON=$(jstr "$smi")
log "device: $smi"
ARCH=${TRAILSIM_GPU_ARCH:-$(echo "$smi" | head -1 | awk -F', ' '{print $2}' | tr -d '.')}
[[ "$ARCH" =~ ^([0-9]+|native)$ ]] || ARCH=native
[[ -n "$SCENES_DIR" ]] || log "no scene library found (TRAILSIM_SCENES_DIR): the scene runs will fail"

# --- 1. Build.
log "configure (CUDA architecture $ARCH) into $BUILD"
if ! timeout 180 cmake -S "$ROOT" -B "$BUILD" -DCMAKE_BUILD_TYPE=Release -DTRAILSIM_CUDA=ON \
    -DTRAILSIM_CUDA_ARCHITECTURES="$ARCH" -DTRAILSIM_BENCH=OFF >"$WORK/configure.log" 2>&1; then
  fail_hard "cmake configure failed: $(tail -c 1500 "$WORK/configure.log")"
fi
grep -q "nvcc not found" "$WORK/configure.log" && fail_hard "cmake did not find nvcc: no CUDA build possible"
log "build"
TARGETS=(trailsim trailsim_trace_compare trailsim_cuda_bench test_cuda_gpu test_cuda_body)
rc=0
timeout 300 cmake --build "$BUILD" -j "$JOBS" --target "${TARGETS[@]}" >"$WORK/build.log" 2>&1 || rc=$?
if [[ $rc -eq 124 ]]; then
  fail_hard "build timed out after 300 s: $(tail -c 500 "$WORK/build.log")"
elif [[ $rc -ne 0 ]]; then
  fail_hard "build failed: $( (grep -m5 -E 'error|Error' "$WORK/build.log" || tail -c 1000 "$WORK/build.log") | head -c 1500)"
fi
BIN="$BUILD/bin"
log "built in ${SECONDS}s"

# --- 2. GPU tests (first: quick, and they say most when something is off).
for t in test_cuda_gpu test_cuda_body; do
  exe="$BUILD/tests/$t"
  [[ -x "$exe" ]] || { TESTS+=("{\"name\": \"$t\", \"passed\": false, \"tail\": \"not built\"}"); STATUS=failed; continue; }
  log "$t"
  if timeout 120 "$exe" --gtest_brief=1 >"$WORK/$t.log" 2>&1; then ok=true; else ok=false; STATUS=failed; fi
  # A GPU test skipped on a GPU machine means the build or the device is off.
  if grep -q 'SKIPPED' "$WORK/$t.log"; then skipped=true; else skipped=false; fi
  [[ $t == test_cuda_gpu ]] && $skipped && STATUS=failed
  TESTS+=("{\"name\": \"$t\", \"passed\": $ok, \"skipped_some\": $skipped, \"tail\": $(jstr "$(tail -c 1500 "$WORK/$t.log")")}")
done

# --- 3. Registers for this architecture.
timeout 120 "$BIN/trailsim" regs default --json >"$WORK/regs_cmd.json" 2>"$WORK/regs_cmd.err" ||
  log "trailsim regs failed: $(tail -c 300 "$WORK/regs_cmd.err")"

# --- 4. Timing (with the in-memory capture check), one process per scene.
tw=${TIMING_SIZE%x*} th=${TIMING_SIZE#*x}
for s in "${TIMING_SCENES[@]}"; do
  cam=$(scene_camera "$s")
  obj="{\"scene\": \"$s\", \"camera\": \"$cam\", \"width\": $tw, \"height\": $th"
  if [[ $SECONDS -ge $BUDGET ]]; then
    TIMING+=("$obj, \"skipped\": \"time budget of ${BUDGET}s spent\"}")
    STATUS=failed
    continue
  fi
  camera_args=()
  [[ $cam == auto ]] || camera_args=(--camera "$cam")
  log "timing $s ($TIMING_SIZE, all methods and ray types)"
  rc=0
  timeout 240 "$BIN/trailsim_cuda_bench" "$(scene_path "$s")" --method all --ray-types all --width "$tw" \
    --height "$th" "${camera_args[@]}" --min-launches 3 --min-seconds 0 --no-host-timing \
    >"$WORK/bench_$s.json" 2>"$WORK/bench_$s.err" || rc=$?
  [[ $rc -eq 0 ]] || STATUS=failed
  TIMING+=("$obj, \"exit\": $rc, \"error\": $(jstr "$(grep -m1 error "$WORK/bench_$s.err" || true)"), \"result\": $(jfile "$WORK/bench_$s.json")}")
done

# --- 5. Trace files: GPU capture against host capture.
fw=${TRACE_SIZE%x*} fh=${TRACE_SIZE#*x}
for s in "${TRACE_SCENES[@]}"; do
  cam=$(scene_camera "$s")
  camera_args=()
  [[ $cam == auto ]] || camera_args=(--camera "$cam")
  for rays in "${RAY_TYPES[@]}"; do
    for method in "${METHODS[@]}"; do
      obj="{\"scene\": \"$s\", \"camera\": \"$cam\", \"width\": $fw, \"height\": $fh, \"ray_type\": \"$rays\", \"method\": \"$method\""
      if [[ $SECONDS -ge $BUDGET ]]; then
        TRACES+=("$obj, \"skipped\": \"time budget of ${BUDGET}s spent\"}")
        STATUS=failed
        continue
      fi
      log "trace files: $s $rays $method"
      common=("$(scene_path "$s")" --rays "$rays" --method "$method" --width "$fw" --height "$fh" "${camera_args[@]}")
      gpu_ok=false cpu_ok=false same=null
      timeout 90 "$BIN/trailsim" capture "${common[@]}" --device cuda -o "$WORK/gpu.trace" --json \
        >"$WORK/gpu_capture.json" 2>"$WORK/gpu_capture.err" && gpu_ok=true
      timeout 90 "$BIN/trailsim" capture "${common[@]}" --device cpu -o "$WORK/cpu.trace" --json \
        >"$WORK/cpu_capture.json" 2>"$WORK/cpu_capture.err" && cpu_ok=true
      : >"$WORK/compare.json"
      if $gpu_ok && $cpu_ok; then
        if timeout 60 "$BIN/trailsim_trace_compare" "$WORK/gpu.trace" "$WORK/cpu.trace" --json \
            >"$WORK/compare.json" 2>"$WORK/compare.err"; then
          same=true
        else
          same=false
        fi
      fi
      [[ "$same" == true ]] || STATUS=failed
      obj+=", \"gpu_capture_ok\": $gpu_ok, \"gpu_capture_error\": $(jstr "$(grep -m1 error "$WORK/gpu_capture.err" || true)")"
      obj+=", \"cpu_capture_ok\": $cpu_ok, \"cpu_capture_error\": $(jstr "$(grep -m1 error "$WORK/cpu_capture.err" || true)")"
      obj+=", \"traces_same\": $same, \"compare\": $(jfile "$WORK/compare.json")}"
      TRACES+=("$obj")
      rm -f "$WORK/gpu.trace" "$WORK/cpu.trace"
    done
  done
done

[[ -f "$BUILD/cuda/regs.json" ]] && cp "$BUILD/cuda/regs.json" "$OUT_DIR/regs.json"
write_summary
[[ "$STATUS" == ok ]] && exit 0 || exit 1
