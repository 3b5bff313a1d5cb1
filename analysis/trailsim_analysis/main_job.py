"""The main job: every method on every ray type of one scene, checked against
Embree, captured, replayed in every unit model, charted and reported.

Steps (each one trailsim command whose --json output is kept):

* ``info SCENE``: the scene, its BVH and hash map;
* ``regs SCENE``: ptxas register report (optional: builds without CUDA have
  none, which is not an error);
* per ray type (primary, shadow, diffuse) and configuration (stack, restart,
  parent, hash with uncle,grand_uncle,postponed, hash with no blocks):
  ``check`` against Embree, ``capture`` into a trace, ``trace-info`` of the
  trace, and ``replay`` of it in each model ``trailsim replay --help`` lists;
  the cycle-model replay of the hash method with its default blocks also
  writes a per-pixel heat map (``--heatmap replay/heatmaps/RAY-hash.exr``:
  OpenEXR, with the raw ``.exr.f32`` and its ``.exr.f32.json`` sidecar beside
  it for the report's previews).

Independent steps run in parallel (up to --jobs, default the number of
cores). A failed step is reported with its command and stderr, the steps that
need it are skipped, and the job exits 2; mismatches against Embree make it
exit 1; both are shown in the report.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import datetime as _dt
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from trailsim_analysis import stats as S
from trailsim_analysis.binary import find_trailsim, parse_models, replay_help, supports_heatmap, trailsim_version

REPO_ROOT = Path(__file__).resolve().parents[2]

#: (method, blocks) of the configurations the main job runs; blocks None for
#: the methods that have none.
CONFIGS: tuple[tuple[str, str | None], ...] = (
    ("stack", None),
    ("restart", None),
    ("parent", None),
    ("hash", S.FULL_BLOCKS),
    ("hash", "none"),
)
#: Run first what others wait for (info gates all, captures feed replays).
KIND_PRIORITY = {"info": 0, "capture": 1, "replay": 2, "check": 3, "regs": 4, "trace_info": 5}
EXIT_MISMATCH = 1
EXIT_FAILED = 2
#: The replay that writes a heat map per ray type: (model, method, blocks).
HEATMAP_REPLAY = ("cycle", "hash", S.FULL_BLOCKS)
HEATMAP_DIR = "replay/heatmaps"


def heatmap_paths(ray: str) -> dict[str, str]:
    """The files `trailsim replay --heatmap` writes for one ray type, relative
    to the output folder: the OpenEXR (the deliverable), the raw float32 data
    and its JSON sidecar (what heatmap.py reads for the previews)."""
    exr = f"{HEATMAP_DIR}/{ray}-hash.exr"
    return {"exr": exr, "data": exr + ".f32", "sidecar": exr + ".f32.json"}


@dataclass
class Step:
    """One trailsim command of the job."""

    id: str
    kind: str
    argv: list[str]
    #: JSON output file, relative to the output folder (stdout goes there).
    out: str
    deps: list[str] = field(default_factory=list)
    meta: dict = field(default_factory=dict)
    #: Exit codes that still mean "the JSON is valid" (check: 1 = mismatches).
    ok_codes: tuple[int, ...] = (0,)
    #: A failing optional step is noted, not counted as a failure.
    optional: bool = False
    #: Files the command writes besides its JSON, each an index entry of its
    #: own ({"kind": ..., "path": ...} relative to the output folder, plus
    #: anything more to record); the step fails if one is missing after it.
    products: list[dict] = field(default_factory=list)

    def command(self) -> str:
        return shlex.join(self.argv)


@dataclass
class Outcome:
    step: Step
    status: str  # "ok", "failed", "skipped", "unavailable"
    seconds: float = 0.0
    rc: int | None = None
    message: str = ""


def slug(config: str) -> str:
    """File-name form of a configuration: hash[uncle,postponed] -> hash-uncle-postponed."""
    return re.sub(r"[^A-Za-z0-9_]+", "-", config).strip("-")


def plan(trailsim: str, scene: str, width: int, height: int, models: list[str], out_dir: Path,
         threads: int = 0, ray_types: tuple[str, ...] = S.RAY_TYPES,
         configs: tuple[tuple[str, str | None], ...] = CONFIGS, with_regs: bool = True,
         heatmaps: bool = True, presets: tuple[str, ...] = ()) -> list[Step]:
    """The job's steps, in no particular order (deps say what waits for what).
    Paths in the commands are under `out_dir`; `threads` goes to --threads and
    --build-threads of the commands that take them (0: trailsim's default,
    all cores). `heatmaps`: the replay named by HEATMAP_REPLAY also writes a
    heat map per ray type (no extra step: one more pass inside that replay).
    `presets`: each trace is also replayed in the cycle model with each of
    them (replay/cycle-PRESET/..., setting preset:PRESET), for the report's
    equal-cost section."""
    out_dir = Path(out_dir)
    t = str(threads)
    res = ["--width", str(width), "--height", str(height)]
    # Every other step waits for info: a scene that cannot be loaded then
    # fails once, with one message, instead of in every command.
    gate = ["info"]
    steps = [Step("info", "info", [trailsim, "info", scene, "--json", "--build-threads", t],
                  "info.json", meta={"scene": scene})]
    if with_regs:
        steps.append(Step("regs", "regs", [trailsim, "regs", scene, "--json", "--build-threads", t], "regs.json",
                          deps=list(gate), meta={"scene": scene}, optional=True))
    for ray in ray_types:
        for method, blocks in configs:
            cfg = S.config_key(method, blocks)
            name = f"{ray}-{slug(cfg)}"
            meta = {"scene": scene, "ray_type": ray, "method": method, "blocks": S.normalize_blocks(blocks),
                    "config": cfg}
            sel = ["--rays", ray, "--method", method] + (["--blocks", blocks] if method == "hash" else [])
            trace = out_dir / "traces" / f"{name}.trace"
            steps.append(Step(f"check {ray} {cfg}", "check",
                              [trailsim, "check", scene, *sel, *res, "--threads", t, "--build-threads", t, "--json"],
                              f"check/{name}.json", deps=list(gate), meta=dict(meta), ok_codes=(0, 1)))
            cap = Step(f"capture {ray} {cfg}", "capture",
                       [trailsim, "capture", scene, *sel, *res, "-o", str(trace), "--threads", t,
                        "--build-threads", t, "--json"],
                       f"capture/{name}.json", deps=list(gate), meta={**meta, "trace": f"traces/{name}.trace"})
            steps.append(cap)
            steps.append(Step(f"trace-info {ray} {cfg}", "trace_info", [trailsim, "trace-info", str(trace), "--json"],
                              f"trace_info/{name}.json", deps=[cap.id], meta=dict(meta)))
            for model in models:
                rep = Step(f"replay {model} {ray} {cfg}", "replay",
                           [trailsim, "replay", str(trace), "--model", model, "--json", "--quiet"],
                           f"replay/{model}/{name}.json", deps=[cap.id],
                           meta={**meta, "model": model, "setting": "default"})
                if heatmaps and (model, method, S.normalize_blocks(blocks)) == (
                        HEATMAP_REPLAY[0], HEATMAP_REPLAY[1], S.normalize_blocks(HEATMAP_REPLAY[2])):
                    hp = heatmap_paths(ray)
                    rep.argv += ["--heatmap", str(out_dir / hp["exr"])]
                    # The index lists the sidecar: heatmap.py (and so the
                    # report) reads the raw data through it; the EXR and the
                    # data file are named beside it.
                    rep.products.append({"kind": "heatmap", "path": hp["sidecar"], "exr": hp["exr"],
                                         "data": hp["data"], "replay": rep.out})
                steps.append(rep)
            for preset in presets:
                steps.append(Step(f"replay cycle {ray} {cfg} preset {preset}", "replay",
                                  [trailsim, "replay", str(trace), "--model", "cycle", "--preset", preset, "--json",
                                   "--quiet"],
                                  f"replay/cycle-{preset}/{name}.json", deps=[cap.id],
                                  meta={**meta, "model": "cycle", "setting": f"preset:{preset}"}))
    ids = [s.id for s in steps]
    assert len(ids) == len(set(ids)), "step ids must be unique"
    return steps


# ---------------------------------------------------------------------------

class Progress:
    """One line per finished step: count, time since the start, status."""

    def __init__(self, total: int, stream=None):
        self.total, self.done, self.t0, self._stream = total, 0, time.monotonic(), stream
        self.lock = threading.Lock()

    @property
    def stream(self):
        return self._stream or sys.stdout

    def elapsed(self) -> float:
        return time.monotonic() - self.t0

    def line(self, text: str) -> None:
        with self.lock:
            print(f"[{self.elapsed():6.1f}s] {text}", file=self.stream, flush=True)

    def finished(self, o: Outcome) -> None:
        with self.lock:
            self.done += 1
            w = len(str(self.total))
            extra = f" ({o.seconds:.1f}s)" if o.status in ("ok", "failed", "unavailable") else ""
            print(f"[{self.elapsed():6.1f}s] {self.done:>{w}}/{self.total} {o.status:<11} {o.step.id}{extra}",
                  file=self.stream, flush=True)
            if o.status == "failed":
                print(f"    command failed (exit {o.rc}): {o.step.command()}", file=self.stream, flush=True)
                for ln in o.message.strip().splitlines()[-8:]:
                    print(f"    | {ln}", file=self.stream, flush=True)


def run_step(step: Step, out_dir: Path, timeout: float) -> Outcome:
    """Runs one command; stdout must be one JSON object, saved to step.out;
    stderr goes to logs/ (kept for people, never parsed)."""
    out = out_dir / step.out
    out.parent.mkdir(parents=True, exist_ok=True)
    for prod in step.products:
        (out_dir / prod["path"]).parent.mkdir(parents=True, exist_ok=True)
    log = out_dir / "logs" / (slug(step.id) + ".stderr.txt")
    log.parent.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    try:
        p = subprocess.run(step.argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, timeout=timeout,
                           cwd=out_dir, text=True)
    except FileNotFoundError as err:
        return Outcome(step, "failed", time.monotonic() - t0, None, f"cannot start: {err}")
    except subprocess.TimeoutExpired as err:
        stderr = err.stderr.decode(errors="replace") if isinstance(err.stderr, bytes) else (err.stderr or "")
        log.write_text(stderr, encoding="utf-8")
        return Outcome(step, "failed", time.monotonic() - t0, None,
                       f"timed out after {timeout:.0f} s\n{stderr[-2000:]}")
    dt = time.monotonic() - t0
    log.write_text(p.stderr, encoding="utf-8")
    bad = "unavailable" if step.optional else "failed"
    if p.returncode not in step.ok_codes:
        return Outcome(step, bad, dt, p.returncode, p.stderr[-3000:] or p.stdout[-3000:])
    try:
        data = json.loads(p.stdout)
    except json.JSONDecodeError as err:
        return Outcome(step, bad, dt, p.returncode, f"stdout is not JSON ({err}); stderr:\n{p.stderr[-2000:]}")
    out.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
    missing = [prod["path"] for prod in step.products
               if not all((out_dir / prod[k]).is_file() for k in ("path", "exr", "data") if k in prod)]
    if missing:
        return Outcome(step, bad, dt, p.returncode,
                       f"the command succeeded but did not write {', '.join(missing)} (or the files beside it); "
                       f"stderr:\n{p.stderr[-2000:]}")
    return Outcome(step, "ok", dt, p.returncode)


def execute(steps: list[Step], out_dir: Path, jobs: int, progress: Progress, timeout: float = 600.0,
            runner=run_step) -> dict[str, Outcome]:
    """Runs the steps, up to `jobs` at once, each once its deps succeeded;
    the dependents of a failed step are skipped."""
    by_id = {s.id: s for s in steps}
    for s in steps:
        for d in s.deps:
            if d not in by_id:
                raise ValueError(f"step {s.id!r} depends on unknown step {d!r}")
    outcomes: dict[str, Outcome] = {}
    pending = sorted(steps, key=lambda s: (KIND_PRIORITY.get(s.kind, 9), s.id))
    running: dict[cf.Future, Step] = {}
    with cf.ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        while pending or running:
            progressed = True
            while progressed:
                progressed = False
                for s in list(pending):
                    failed_dep = next((d for d in s.deps if d in outcomes and outcomes[d].status != "ok"), None)
                    if failed_dep:
                        pending.remove(s)
                        o = Outcome(s, "skipped", message=f"needs {failed_dep!r}, which did not succeed")
                        outcomes[s.id] = o
                        progress.finished(o)
                        progressed = True
                    elif len(running) < max(1, jobs) and all(d in outcomes for d in s.deps):
                        pending.remove(s)
                        running[pool.submit(runner, s, out_dir, timeout)] = s
                        progressed = True
            if not running:
                if pending:  # deps that can never finish: a bug in the plan
                    raise RuntimeError("steps wait on each other: " + ", ".join(s.id for s in pending))
                break
            done, _ = cf.wait(running, return_when=cf.FIRST_COMPLETED)
            for f in done:
                s = running.pop(f)
                try:
                    o = f.result()
                except Exception as err:  # a bug in the runner: report it as the step's failure
                    o = Outcome(s, "failed", message=f"{type(err).__name__}: {err}")
                outcomes[s.id] = o
                progress.finished(o)
    return outcomes


# ---------------------------------------------------------------------------

def write_index(out_dir: Path, steps: list[Step], outcomes: dict[str, Outcome], settings: dict,
                version: str | None, elapsed: float) -> Path:
    files = []
    for s in steps:
        o = outcomes.get(s.id)
        if o and o.status == "ok":
            files.append({"kind": s.kind, "path": s.out, "command": s.command(), "seconds": round(o.seconds, 3),
                          **s.meta})
            for prod in s.products:
                files.append({**s.meta, "command": s.command(), "seconds": round(o.seconds, 3), **prod})
    failures = [{"step": o.step.id, "kind": o.step.kind, "command": o.step.command(), "rc": o.rc,
                 "message": o.message[-3000:]} for o in outcomes.values() if o.status == "failed"]
    skipped = [{"step": o.step.id, "message": o.message} for o in outcomes.values() if o.status == "skipped"]
    unavailable = [{"step": o.step.id, "command": o.step.command(), "rc": o.rc, "message": o.message[-1000:]}
                   for o in outcomes.values() if o.status == "unavailable"]
    index = {"format": S.INDEX_FORMAT, "version": S.INDEX_VERSION,
             "created": _dt.datetime.now().isoformat(timespec="seconds"), "trailsim_version": version,
             "settings": settings, "elapsed_seconds": round(elapsed, 2), "files": files, "failures": failures,
             "skipped": skipped, "unavailable": unavailable}
    p = out_dir / "index.json"
    p.write_text(json.dumps(index, indent=2) + "\n", encoding="utf-8")
    return p


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog="python -m trailsim_analysis main-job", description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", default="default", help="scene file or procedural scene name (default: default)")
    ap.add_argument("--width", type=int, default=320, help="image width in pixels (default 320)")
    ap.add_argument("--height", type=int, default=240, help="image height in pixels (default 240)")
    ap.add_argument("--out", help="output folder (default: report-YYYYmmdd-HHMMSS/ in the repository)")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="steps run at once (default: cores)")
    ap.add_argument("--threads", type=int, default=None,
                    help="--threads of each trailsim command (default: cores / jobs, at least 1)")
    ap.add_argument("--models", help="comma list of replay models (default: all that trailsim replay --help lists)")
    ap.add_argument("--trailsim", help="trailsim binary (default: $TRAILSIM_BUILD_DIR/bin/trailsim or build/bin/trailsim)")
    ap.add_argument("--keep-traces", action="store_true", help="keep the trace files (deleted after replay otherwise)")
    ap.add_argument("--no-heatmaps", action="store_true",
                    help="do not write the per-pixel heat maps (replay/heatmaps/RAY-hash.exr, from the cycle-model "
                         "replay of the hash method)")
    ap.add_argument("--step-timeout", type=float, default=600.0, help="seconds one command may take (default 600)")
    ap.add_argument("--whatifs", metavar="DIR",
                    help="link the report to the what-if report in DIR (made by scripts/whatifs.sh --out DIR, "
                         "which the main job does not run); noted as missing when DIR has none")
    ap.add_argument("--presets", default="unit,gpu-titanx",
                    help="comma list of presets (trailsim config --presets) each trace is also replayed in with the "
                         "cycle model, for the report's equal-cost section; none: no such replays "
                         "(default: unit,gpu-titanx)")
    a = ap.parse_args(argv)
    if a.width < 1 or a.height < 1:
        ap.error("--width and --height must be at least 1")
    if a.jobs < 1:
        ap.error("--jobs must be at least 1")
    return a


def main(argv: list[str] | None = None) -> int:
    a = parse_args(argv)
    t0 = time.monotonic()
    trailsim = find_trailsim(a.trailsim)
    if not trailsim.is_file() or not os.access(trailsim, os.X_OK):
        print(f"main-job: no trailsim binary at {trailsim}; build it first (./scripts/build.sh), or pass --trailsim",
              file=sys.stderr)
        return EXIT_FAILED
    out_dir = Path(a.out) if a.out else REPO_ROOT / f"report-{_dt.datetime.now():%Y%m%d-%H%M%S}"
    out_dir = out_dir.resolve()
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "traces").mkdir(exist_ok=True)

    help_text = replay_help(trailsim)
    if a.models:
        models = [m.strip() for m in a.models.split(",") if m.strip()]
    else:
        models = parse_models(help_text)
        if not models:
            print(f"main-job: '{trailsim} replay --help' lists no --model choices; replaying with 'cycle'",
                  file=sys.stderr)
            models = ["cycle"]
    cores = os.cpu_count() or 1
    threads = a.threads if a.threads is not None else max(1, cores // a.jobs)
    # Heat maps come from the cycle-model replay; say why when there are none.
    heatmap_note = None
    if a.no_heatmaps:
        heatmap_note = "not asked for (--no-heatmaps)"
    elif not supports_heatmap(help_text):
        heatmap_note = f"'{trailsim} replay --help' lists no --heatmap (a trailsim built before heat maps)"
    elif HEATMAP_REPLAY[0] not in models:
        heatmap_note = f"the {HEATMAP_REPLAY[0]} model, whose replay writes them, is not among the models run"
    if heatmap_note:
        print(f"main-job: no heat maps: {heatmap_note}", file=sys.stderr)
    # The equal-cost section's replays: each trace in the cycle model with each preset.
    presets: tuple[str, ...] = ()
    if a.presets != "none" and "cycle" in models and re.search(r"(^|[\s,])--preset\b", help_text, re.M):
        presets = tuple(p.strip() for p in a.presets.split(",") if p.strip())
    elif a.presets != "none":
        print("main-job: no preset replays (the cycle model is not run, or this trailsim has no replay --preset)",
              file=sys.stderr)
    steps = plan(str(trailsim), a.scene, a.width, a.height, models, out_dir, threads=threads,
                 heatmaps=heatmap_note is None, presets=presets)
    progress = Progress(len(steps))
    progress.line(f"main job: scene {a.scene}, {a.width}x{a.height}, models {', '.join(models)}, "
                  f"{len(steps)} steps, {a.jobs} at once, {threads} thread(s) each -> {out_dir}")
    outcomes = execute(steps, out_dir, a.jobs, progress, timeout=a.step_timeout)

    if not a.keep_traces:
        shutil.rmtree(out_dir / "traces", ignore_errors=True)
    settings = {"scene": a.scene, "width": a.width, "height": a.height, "models": models, "jobs": a.jobs,
                "presets": list(presets),
                "threads": threads, "trailsim": str(trailsim), "traces_kept": bool(a.keep_traces),
                "heatmaps": heatmap_note or f"{HEATMAP_DIR}/RAY-hash.exr"}
    if a.whatifs:
        settings["whatifs"] = str(Path(a.whatifs).resolve())
    write_index(out_dir, steps, outcomes, settings, trailsim_version(trailsim), time.monotonic() - t0)

    from trailsim_analysis import report  # matplotlib is slow to import: only now

    progress.line("drawing charts and writing the report")
    try:
        html = report.write_report(out_dir)
    except Exception as err:  # the JSON is all there: say so, and fail
        print(f"main-job: writing the report failed: {type(err).__name__}: {err}", file=sys.stderr)
        raise
    # The index's elapsed time covers the commands; the report took this long more.
    failed = [o for o in outcomes.values() if o.status == "failed"]
    skipped = [o for o in outcomes.values() if o.status == "skipped"]
    checks = S.load_dataset(out_dir).check_results()
    mismatches = sum(S.number(c.get("mismatches")) or 0 for c in checks)
    progress.line(f"done: {sum(o.status == 'ok' for o in outcomes.values())} steps ok, {len(failed)} failed, "
                  f"{len(skipped)} skipped, {int(mismatches)} mismatches against Embree")
    for o in failed:
        print(f"FAILED: {o.step.id}: {o.step.command()} (exit {o.rc})", file=sys.stderr)
    for c in checks:
        if (S.number(c.get("mismatches")) or 0) > 0:
            print(f"MISMATCH: {c['ray_type']} {c['config']}: {int(c['mismatches'])} of {int(c['rays'] or 0)} rays "
                  f"differ from Embree ({c['path']})", file=sys.stderr)
    print(f"output folder: {out_dir}")
    print(f"report: {html}")
    if failed:
        return EXIT_FAILED
    if mismatches:
        return EXIT_MISMATCH
    return 0
