"""Parameter sweeps: what-ifs over the unit's configuration, scenes, ray types,
methods and building blocks, run on a Dask cluster (or in-process).

A sweep file (YAML, see analysis/README.md "Sweeps") names fixed values and
axes; the sweep is the Cartesian product of the axes. Each point is one
``trailsim replay`` of one trace with one configuration; each trace is
captured once and shared by every point with the same (scene, ray type,
method, blocks, resolution, seed, capture options).

    python -m trailsim_analysis sweep FILE [--out DIR] [--workers N]
        [--scheduler ADDRESS] [--serial] [--max-points N] [--scene S]
        [--width W] [--height H] [--set KEY=VALUE ...]

Output folder::

    plan.json              every point of the sweep (spec and id), written first
    points/ID.json         one per point: status ok/failed, error, attempts, run id, the replay's JSON
    configs/ID.json        the configuration overrides passed to trailsim replay --config
    traces/KEY.trace       the captured traces (KEY.json: the capture's summary)
    table.parquet, table.csv   one row per point: every parameter and every scalar statistic
    charts/NAME.png        the sweep's charts (NAME.csv: the numbers drawn)
    sweep.json             summary of the last run: counts, elapsed time, command, files
    report.html            the sweep's report (sweep_report): settings, the reading, charts, every point

Point and trace files are written atomically (temporary name, then
os.replace): a sweep stopped at any moment and started again skips the
points and traces that are done. The task functions (sweep_tasks) are plain
functions that call trailsim through subprocess; a Dask LocalCluster on this
machine's cores runs them by default, ``--scheduler`` sends them to an
existing cluster through the same Client code, ``--serial`` runs them
in-process without Dask.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import difflib
import hashlib
import itertools
import json
import os
import re
import shlex
import signal
import sys
import threading
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from trailsim_analysis import stats as S
from trailsim_analysis import sweep_tasks as T
from trailsim_analysis.binary import discover_models, find_trailsim, trailsim_json
from trailsim_analysis.scenes import looks_like_path, scene_stem

REPO_ROOT = Path(__file__).resolve().parents[2]
ANALYSIS_DIR = Path(__file__).resolve().parents[1]
#: Ready-made sweeps; FILE may name one of them without path or suffix.
SWEEPS_DIR = ANALYSIS_DIR / "sweeps"

#: The dimensions of a point besides capture options and configuration
#: parameters; each is also a column of the table.
DIMENSIONS = ("scene", "ray_type", "method", "blocks", "model", "width", "height", "seed")
DEFAULTS: dict[str, Any] = {"scene": "default", "ray_type": "primary", "method": "hash", "blocks": S.FULL_BLOCKS,
                            "model": "cycle", "width": 64, "height": 48, "seed": 1}
ALIASES = {"rays": "ray_type", "ray": "ray_type", "ray_types": "ray_type", "scenes": "scene", "methods": "method",
           "models": "model", "seeds": "seed"}
METHODS = ("stack", "restart", "parent", "hash")
#: capture options the sweep sets itself (not allowed as capture.NAME).
RESERVED_CAPTURE = {"rays", "method", "blocks", "width", "height", "seed", "o", "output", "threads", "build-threads",
                    "json", "device", "help", "h"}
TOP_KEYS = {"name", "description", "fixed", "axes", "chart", "charts"}
CHART_KEYS = {"name", "title", "x", "y", "series", "panels", "logx", "logy", "xlabel", "ylabel"}

EXIT_OK, EXIT_POINTS_FAILED, EXIT_ERROR, EXIT_INCOMPLETE = 0, 1, 2, 3


class SweepError(Exception):
    """The user's fault (bad sweep file, unknown parameter, missing scene or
    binary): said in words, exit 2."""


# ---------------------------------------------------------------------------
# The sweep file

@dataclass
class Axis:
    key: str
    values: list
    labels: list[str] | None = None


@dataclass
class Sweep:
    name: str
    description: str = ""
    source: Path | None = None
    fixed: dict[str, Any] = field(default_factory=dict)
    axes: list[Axis] = field(default_factory=list)
    charts: list[dict] = field(default_factory=list)

    def axis(self, key: str) -> Axis | None:
        return next((a for a in self.axes if a.key == key), None)


def canonical_key(key: Any) -> str:
    """A sweep key in canonical form: a dimension (aliases such as ``rays``
    resolved), ``capture.OPTION``, or a dotted configuration path."""
    if not isinstance(key, str) or not key.strip():
        raise SweepError(f"sweep key {key!r} is not a name")
    k = ALIASES.get(key.strip(), key.strip())
    if k in DIMENSIONS:
        return k
    if k.startswith("capture."):
        opt = k[len("capture."):]
        if not re.fullmatch(r"[a-z][a-z0-9-]*", opt):
            raise SweepError(f"{key!r}: capture options are named like capture.leaf-size (trailsim capture --help)")
        if opt in RESERVED_CAPTURE:
            raise SweepError(f"{key!r}: the sweep sets --{opt} itself (use the sweep keys "
                             f"{', '.join(DIMENSIONS)} for those)")
        return k
    if "." in k and all(re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", p) for p in k.split(".")):
        return k
    raise SweepError(f"unknown sweep key {key!r}: use one of {', '.join(DIMENSIONS)} (or rays), capture.OPTION, "
                     f"or a dotted configuration path such as memory.latency (trailsim config --describe)")


def column_of(key: str) -> str:
    """The table column of a sweep key: dimensions and capture.* as they are,
    configuration paths prefixed with ``config.``."""
    return key if key in DIMENSIONS or key.startswith("capture.") else f"config.{key}"


def _is_scalar(v: Any) -> bool:
    return v is None or isinstance(v, (str, int, float, bool))


def _axis(key: str, raw: Any) -> Axis:
    if isinstance(raw, dict):
        if not raw:
            raise SweepError(f"axis {key!r} has no values")
        labels, values = [str(k) for k in raw], list(raw.values())
    elif isinstance(raw, (list, tuple)):
        if not raw:
            raise SweepError(f"axis {key!r} has no values")
        labels, values = None, list(raw)
    else:
        labels, values = None, [raw]
    for v in values:
        if not _is_scalar(v):
            raise SweepError(f"axis {key!r}: value {v!r} is not a single number or string")
    return Axis(key, values, labels)


def parse_sweep(data: Any, name: str, source: Path | None = None) -> Sweep:
    """A Sweep from the parsed YAML (a mapping). Unknown keys are refused."""
    if not isinstance(data, dict):
        raise SweepError(f"{source or name}: a sweep file is a mapping (name, fixed, axes, chart)")
    unknown = sorted(set(data) - TOP_KEYS)
    if unknown:
        raise SweepError(f"{source or name}: unknown top-level key(s) {', '.join(map(repr, unknown))}; "
                         f"allowed: {', '.join(sorted(TOP_KEYS))}")
    sw = Sweep(name=str(data.get("name") or name), description=str(data.get("description") or "").strip(),
               source=source)
    for k, v in (data.get("fixed") or {}).items():
        ck = canonical_key(k)
        if not _is_scalar(v):
            raise SweepError(f"fixed {k!r}: {v!r} is not a single value (a list of values goes under axes)")
        sw.fixed[ck] = v
    if not isinstance(data.get("axes") or {}, dict):
        raise SweepError("axes: a mapping of key to list of values")
    for k, v in (data.get("axes") or {}).items():
        ck = canonical_key(k)
        if sw.axis(ck):
            raise SweepError(f"axis {k!r} given twice")
        if ck in sw.fixed:
            raise SweepError(f"{k!r} is both fixed and an axis")
        sw.axes.append(_axis(ck, v))
    charts = data.get("charts") or ([data["chart"]] if data.get("chart") else [])
    if not isinstance(charts, list):
        raise SweepError("charts: a list of charts (or chart: one chart)")
    for i, c in enumerate(charts):
        if not isinstance(c, dict) or "x" not in c or "y" not in c:
            raise SweepError(f"chart {i + 1}: needs at least x and y")
        bad = sorted(set(c) - CHART_KEYS)
        if bad:
            raise SweepError(f"chart {i + 1}: unknown key(s) {', '.join(bad)}; allowed: {', '.join(sorted(CHART_KEYS))}")
        c = dict(c)
        c.setdefault("name", sw.name if len(charts) == 1 else f"{sw.name}-{i + 1}")
        sw.charts.append(c)
    return sw


def resolve_sweep_file(path: str) -> Path:
    """FILE as given, else a ready-made sweep of that name in analysis/sweeps/."""
    p = Path(path)
    if p.is_file():
        return p
    for cand in (SWEEPS_DIR / path, SWEEPS_DIR / f"{path}.yaml", SWEEPS_DIR / f"{path}.yml"):
        if cand.is_file():
            return cand
    ready = sorted(q.stem for q in SWEEPS_DIR.glob("*.yaml"))
    raise SweepError(f"no sweep file {path!r} (ready-made: {', '.join(ready) or 'none'})")


def load_sweep(path: str | Path) -> Sweep:
    import yaml

    p = resolve_sweep_file(str(path))
    try:
        data = yaml.safe_load(p.read_text(encoding="utf-8"))
    except yaml.YAMLError as err:
        raise SweepError(f"{p}: not valid YAML: {err}") from None
    return parse_sweep(data, p.stem, p.resolve())


def apply_overrides(sw: Sweep, overrides: list[tuple[str, Any]]) -> None:
    """Command-line overrides: a single value replaces the fixed value and
    drops an axis of that key; a list (or mapping) makes or replaces an axis."""
    for k, v in overrides:
        ck = canonical_key(k)
        if _is_scalar(v):
            sw.axes = [a for a in sw.axes if a.key != ck]
            sw.fixed[ck] = v
        else:
            sw.fixed.pop(ck, None)
            ax = _axis(ck, v)
            old = sw.axis(ck)
            if old:
                sw.axes[sw.axes.index(old)] = ax
            else:
                sw.axes.append(ax)


def parse_set(text: str) -> tuple[str, Any]:
    """--set KEY=VALUE; VALUE is read as YAML ("[100, 200]" is a list: an axis)."""
    import yaml

    if "=" not in text:
        raise SweepError(f"--set {text!r}: expected KEY=VALUE")
    k, v = text.split("=", 1)
    try:
        return k.strip(), yaml.safe_load(v)
    except yaml.YAMLError:
        return k.strip(), v


# ---------------------------------------------------------------------------
# Points

def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_]+", "-", str(text)).strip("-") or "x"


def _digest(obj: Any, n: int = 16) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True, separators=(",", ":")).encode()).hexdigest()[:n]


def resolve_scene(scene: Any, bases: list[Path]) -> str:
    """A scene file as an absolute path (tried against each base folder in
    turn), or a procedural scene name as it is."""
    s = str(scene)
    if not looks_like_path(s):
        return s
    p = Path(s).expanduser()
    cands = [p] if p.is_absolute() else [b / p for b in bases]
    for c in cands:
        if c.is_file():
            return str(c.resolve())
    raise SweepError(f"scene file {s!r} not found (looked in {', '.join(str(b) for b in bases)})")


def _positive_int(key: str, v: Any) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or int(v) != v or int(v) < 1:
        raise SweepError(f"{key}: {v!r} is not a positive whole number")
    return int(v)


def make_point(values: dict[str, Any], labels: dict[str, str], blocks_swept: bool, bases: list[Path]) -> dict:
    """One point's spec (a plain dict: it travels to the workers) from the
    values of every key."""
    scene = resolve_scene(values["scene"], bases)
    ray = str(values["ray_type"])
    if ray not in S.RAY_TYPES:
        raise SweepError(f"ray_type {ray!r}: use one of {', '.join(S.RAY_TYPES)}")
    method = str(values["method"])
    if method not in METHODS:
        raise SweepError(f"method {method!r}: use one of {', '.join(METHODS)}")
    ignored = []
    if method == "hash":
        raw = str(values["blocks"] if values["blocks"] is not None else "none")
        blocks = S.normalize_blocks(raw)
        bad = [b for b in blocks.split(",") if b != "none" and b not in S.BLOCK_ORDER]
        if bad:
            raise SweepError(f"blocks {raw!r}: unknown block(s) {', '.join(bad)}; known: "
                             f"{', '.join(S.BLOCK_ORDER)}, or none, all")
    else:
        # The other methods have no building blocks: one point, whatever the axis says.
        blocks = "none"
        if blocks_swept:
            ignored.append("blocks")
            labels = {k: v for k, v in labels.items() if k != "blocks"}
    width, height = _positive_int("width", values["width"]), _positive_int("height", values["height"])
    seed = values["seed"]
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise SweepError(f"seed: {seed!r} is not a whole number >= 0")
    capture = {k[len("capture."):]: v for k, v in values.items() if k.startswith("capture.")}
    config = {k: v for k, v in values.items() if k not in DIMENSIONS and not k.startswith("capture.")}
    model = str(values["model"])
    trace_id = {"scene": scene, "ray_type": ray, "method": method, "blocks": blocks, "width": width,
                "height": height, "seed": seed, "capture": capture}
    cfg_name = S.config_key(method, blocks)
    trace_key = f"{_slug(scene_stem(scene))}-{ray}-{_slug(cfg_name)}-{width}x{height}-s{seed}-{_digest(trace_id, 8)}"
    ident = {**trace_id, "model": model, "config": config}
    return {"id": _digest(ident), "scene": scene, "ray_type": ray, "method": method, "blocks": blocks,
            "config_name": cfg_name, "model": model, "width": width, "height": height, "seed": seed,
            "capture": capture, "config": config, "labels": labels, "ignored": ignored,
            "trace_key": trace_key, "trace": f"traces/{trace_key}.trace"}


def expand(sw: Sweep, bases: list[Path] | None = None) -> list[dict]:
    """Every point of the sweep, in the order of the axes (the last axis
    varies fastest). Points that come out the same (the blocks of a method
    that has none) are kept once."""
    bases = bases or [Path.cwd()] + ([sw.source.parent] if sw.source else [])
    base = {**DEFAULTS, **sw.fixed}
    blocks_swept = sw.axis("blocks") is not None
    points, seen = [], {}
    for combo in itertools.product(*[range(len(a.values)) for a in sw.axes]):
        values, labels = dict(base), {}
        for a, i in zip(sw.axes, combo):
            values[a.key] = a.values[i]
            if a.labels:
                labels[column_of(a.key)] = a.labels[i]
        p = make_point(values, labels, blocks_swept, bases)
        if p["id"] in seen:
            continue
        seen[p["id"]] = p
        points.append(p)
    return points


def check_config_keys(points: list[dict], defaults: dict) -> None:
    """Refuses configuration paths that trailsim does not have (a typo would
    otherwise fail every point the same way)."""
    known = set(_flat_keys(defaults))
    for p in points:
        for k in p["config"]:
            if k not in known:
                near = difflib.get_close_matches(k, sorted(known), n=1)
                hint = f" (did you mean {near[0]!r}?)" if near else ""
                raise SweepError(f"unknown configuration parameter {k!r}{hint}; "
                                 f"`trailsim config --describe` lists every parameter")


def _flat_keys(d: dict, prefix: str = "") -> list[str]:
    out = []
    for k, v in d.items():
        if isinstance(v, dict):
            out += _flat_keys(v, f"{prefix}{k}.")
        else:
            out.append(prefix + k)
    return out


def capture_argv(trailsim: str, p: dict, out: Path, threads: int) -> list[str]:
    argv = [trailsim, "capture", p["scene"], "--rays", p["ray_type"], "--method", p["method"]]
    if p["method"] == "hash":
        argv += ["--blocks", p["blocks"]]
    argv += ["--width", str(p["width"]), "--height", str(p["height"]), "--seed", str(p["seed"])]
    for opt, v in sorted(p["capture"].items()):
        if v is True:
            argv.append(f"--{opt}")
        elif v is not False and v is not None:
            argv += [f"--{opt}", str(v)]
    return argv + ["-o", str(out / p["trace"]), "--threads", str(threads), "--build-threads", str(threads), "--json"]


def replay_argv(trailsim: str, p: dict, out: Path) -> list[str]:
    return [trailsim, "replay", str(out / p["trace"]), "--model", p["model"], "--json", "--quiet"]


def point_label(p: dict, sw: Sweep) -> str:
    """The point's axis values, e.g. ``ray_type=primary method=hash memory.latency=400``."""
    parts = []
    for a in sw.axes:
        col = column_of(a.key)
        if a.key in p.get("ignored", []):
            continue
        if a.key in DIMENSIONS:
            v = p[a.key]
            if a.key == "scene":
                v = scene_stem(v)
        elif a.key.startswith("capture."):
            v = p["capture"][a.key[len("capture."):]]
        else:
            v = p["config"][a.key]
        parts.append(f"{a.key}={p['labels'].get(col, v)}")
    return " ".join(parts) or p["config_name"]


# ---------------------------------------------------------------------------
# Running

class Progress:
    """One line on stderr per finished point or capture: points done/total,
    failed, traces, elapsed time."""

    def __init__(self, total: int, done_before: int, captures: int, stream=None):
        self.total, self.done, self.failed, self.ran = total, done_before, 0, 0
        self.captures, self.captured = captures, 0
        self.t0 = time.monotonic()
        self._stream = stream
        self.lock = threading.Lock()

    @property
    def stream(self):
        return self._stream or sys.stderr

    def elapsed(self) -> float:
        return time.monotonic() - self.t0

    def line(self, text: str) -> None:
        with self.lock:
            print(f"sweep [{self.elapsed():7.1f}s] {text}", file=self.stream, flush=True)

    def _status(self) -> str:
        w = len(str(self.total))
        return (f"{self.done:>{w}}/{self.total} points done, {self.failed} failed, "
                f"traces {self.captured}/{self.captures}")

    def capture(self, res: dict) -> None:
        with self.lock:
            self.captured += 1
        what = "captured" if res.get("ok") else f"CAPTURE FAILED ({res.get('error')})"
        self.line(f"{self._status()} | {what} {res.get('key')} ({res.get('seconds', 0):.1f}s)")

    def point(self, rec: dict, label: str) -> None:
        with self.lock:
            self.done += 1
            self.ran += 1
            if rec.get("status") != "ok":
                self.failed += 1
        if rec.get("status") == "ok":
            what = f"ok     {label} ({rec.get('seconds') or 0:.2f}s)"
        else:
            what = f"FAILED {label}: {rec.get('error')}"
        self.line(f"{self._status()} | {what}")


def _failed_record(job: dict, err: BaseException) -> dict:
    """A point whose task raised (a bug, or a worker that died twice): recorded
    as failed from the client side, like a failed replay."""
    p = job["point"]
    rec = {"format": T.POINT_FORMAT, "version": T.POINT_VERSION, "point": p["id"], "status": "failed",
           "error": f"task raised {type(err).__name__}: {err}", "attempts": 0, "run_id": job["run_id"],
           "started": None, "finished": T._now(), "seconds": None, "host": None, "pid": os.getpid(),
           "trace": p["trace"], "spec": p, "command": None, "stderr": None, "stats": None}
    T.atomic_write_json(Path(job["out"]) / "points" / f"{p['id']}.json", rec)
    return rec


def run_serial(cap_jobs: dict[str, dict], rep_jobs: list[dict], ready: dict[str, dict], progress: Progress,
               labels: dict[str, str]) -> None:
    """The same task functions, in-process, one after the other."""
    caps = dict(ready)
    for job in rep_jobs:
        key = job["point"]["trace_key"]
        if key not in caps:
            try:
                caps[key] = T.capture_task(cap_jobs[key])
            except Exception as err:  # a bug in the task: the points of this trace fail, the rest go on
                caps[key] = {"ok": False, "key": key, "error": f"{type(err).__name__}: {err}"}
            progress.capture(caps[key])
        try:
            rec = T.replay_task(job, caps[key])
        except Exception as err:
            rec = _failed_record(job, err)
        progress.point(rec, labels[job["point"]["id"]])


def run_dask(client, cap_jobs: dict[str, dict], rep_jobs: list[dict], ready: dict[str, dict], progress: Progress,
             labels: dict[str, str], run_id: str) -> None:
    """The task functions on a Dask cluster: each capture is one task, each
    replay a task that waits for its capture's future."""
    from dask.distributed import as_completed

    tag = run_id[:8]
    cap_futs = {k: client.submit(T.capture_task, job, key=f"capture-{k}-{tag}", pure=False, priority=10)
                for k, job in cap_jobs.items()}
    jobs_of = {}
    futs = list(cap_futs.values())
    for job in rep_jobs:
        key = job["point"]["trace_key"]
        dep = cap_futs[key] if key in cap_futs else ready[key]
        f = client.submit(T.replay_task, job, dep, key=f"replay-{job['point']['id']}-{tag}", pure=False)
        jobs_of[f.key] = job
        futs.append(f)
    cap_keys = {f.key: k for k, f in cap_futs.items()}
    for f in as_completed(futs):
        if f.key in cap_keys:
            try:
                res = f.result()
            except Exception as err:
                res = {"ok": False, "key": cap_keys[f.key], "error": f"task raised {type(err).__name__}: {err}"}
            progress.capture(res)
            continue
        job = jobs_of[f.key]
        try:
            rec = f.result()
        except Exception as err:
            rec = _failed_record(job, err)
        progress.point(rec, labels[job["point"]["id"]])
        f.release()


def make_client(workers: int, scheduler: str | None):
    """A Dask Client: to `scheduler` when given, else to a new LocalCluster of
    `workers` processes with one thread each. Returns (client, cluster)."""
    import logging

    from dask.distributed import Client, LocalCluster

    if scheduler:
        return Client(scheduler, timeout="30s"), None
    # Worker processes import trailsim_analysis by name: make sure they can.
    pp = os.environ.get("PYTHONPATH", "")
    if str(ANALYSIS_DIR) not in pp.split(os.pathsep):
        os.environ["PYTHONPATH"] = str(ANALYSIS_DIR) + (os.pathsep + pp if pp else "")
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                           silence_logs=logging.ERROR)
    return Client(cluster), cluster


def probe_workers(client, trailsim: str, out: Path) -> int:
    """Runs sweep_tasks.probe on every worker, and once as a task through the
    scheduler (which unpickles the task graph, so it too must import
    trailsim_analysis); refuses a cluster that cannot import the package, run
    trailsim or write into OUT."""
    hint = (f"start the scheduler and the workers with trailsim_analysis importable (PYTHONPATH={ANALYSIS_DIR}) "
            f"in the same Python environment as this one")
    try:
        res = client.run(T.probe, trailsim, str(out))
    except Exception as err:
        raise SweepError(f"the Dask workers cannot run the sweep's tasks ({type(err).__name__}: {err}); "
                         f"{hint}") from None
    if not res:
        raise SweepError("the Dask cluster has no workers")
    bad = {w: r["problems"] for w, r in res.items() if not r.get("ok")}
    if bad:
        w, probs = next(iter(bad.items()))
        raise SweepError(f"{len(bad)} of {len(res)} Dask worker(s) cannot run the sweep, e.g. {w}: "
                         f"{'; '.join(probs)} (the binary and OUT must be at the same paths on every worker)")
    try:
        client.submit(T.probe, trailsim, str(out), pure=False).result(timeout=120)
    except Exception as err:
        first = str(err).strip().splitlines()[0] if str(err).strip() else ""
        raise SweepError(f"a task sent through the Dask scheduler failed ({type(err).__name__}: {first}); "
                         f"{hint}") from None
    return len(res)


# ---------------------------------------------------------------------------

def default_out(sw: Sweep, points: list[dict]) -> Path:
    scenes = sorted({scene_stem(p["scene"]) for p in points})
    res = sorted({f"{p['width']}x{p['height']}" for p in points})
    sc = _slug(scenes[0]) if len(scenes) == 1 else f"{len(scenes)}scenes"
    rs = res[0] if len(res) == 1 else f"{len(res)}res"
    return REPO_ROOT / "out" / "sweeps" / f"{_slug(sw.name)}-{sc}-{rs}"


def write_plan(out: Path, sw: Sweep, points: list[dict]) -> Path:
    """OUT/plan.json: the sweep (name, description, fixed values, axes,
    charts) and every point, written before anything runs."""
    return T.atomic_write_json(Path(out) / "plan.json", {
        "format": "trailsim-sweep-plan", "version": 1, "name": sw.name, "description": sw.description,
        "source": str(sw.source) if sw.source else None, "fixed": sw.fixed,
        "axes": [{"key": x.key, "column": column_of(x.key), "values": x.values, "labels": x.labels} for x in sw.axes],
        "charts": sw.charts, "points": points})


def point_done(out: Path, pid: str, retry_failed: bool) -> dict | None:
    """The point's record when it is done (ok, or failed unless retry_failed)."""
    rec = T.read_json(out / "points" / f"{pid}.json")
    if not isinstance(rec, dict) or rec.get("point") != pid or rec.get("status") not in ("ok", "failed"):
        return None
    if rec["status"] == "failed" and retry_failed:
        return None
    return rec


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog="python -m trailsim_analysis sweep",
                                 description="Run a parameter sweep (YAML) of trailsim replays, on a Dask cluster "
                                             "or in-process; write one table (Parquet and CSV) and the sweep's charts.")
    ap.add_argument("file", help="sweep file (YAML), or the name of a ready-made one in analysis/sweeps/ "
                                 "(memory_latency, rays_in_flight, hash_placement, building_blocks, stack_entries)")
    ap.add_argument("--out", help="output folder (default: out/sweeps/NAME-SCENE-WxH in the repository); "
                                  "running again into the same folder skips the points that are done")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1,
                    help="worker processes of the local Dask cluster (default: cores)")
    ap.add_argument("--scheduler", help="address of an existing Dask scheduler (e.g. tcp://host:8786) instead of a "
                                        "local cluster; the trailsim binary and OUT must be at the same paths there")
    ap.add_argument("--serial", action="store_true", help="run the tasks in this process, one by one, without Dask")
    ap.add_argument("--max-points", type=int, help="run at most N of the points not yet done, then stop (exit 3 "
                                                   "while points are left)")
    ap.add_argument("--scene", help="override the sweep's scene (a file, relative to here, or a procedural name)")
    ap.add_argument("--width", type=int, help="override the image width")
    ap.add_argument("--height", type=int, help="override the image height")
    ap.add_argument("--seed", type=int, help="override the seed")
    ap.add_argument("--model", help="override the replay model")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="override any sweep key (value read as YAML: a list makes it an axis); may repeat")
    ap.add_argument("--threads", type=int, help="--threads / --build-threads of each capture (default: all cores "
                                                "with --serial, cores / workers locally, 1 with --scheduler)")
    ap.add_argument("--trailsim", help="trailsim binary (default: $TRAILSIM_BUILD_DIR/bin/trailsim or "
                                       "build/bin/trailsim)")
    ap.add_argument("--timeout", type=float, default=3600.0, help="seconds one trailsim command may take (default 3600)")
    ap.add_argument("--retry-failed", action="store_true", help="run again the points recorded as failed")
    ap.add_argument("--dry-run", action="store_true", help="list the points and traces, run nothing")
    ap.add_argument("--no-charts", action="store_true", help="write the table and report but no charts")
    argv = list(sys.argv[1:] if argv is None else argv)
    a = ap.parse_args(argv)
    a.command = "python -m trailsim_analysis sweep " + shlex.join(str(x) for x in argv)
    if a.workers < 1:
        ap.error("--workers must be at least 1")
    if a.max_points is not None and a.max_points < 0:
        ap.error("--max-points must be at least 0")
    return a


def _terminate(signum, frame):
    # SIGTERM (a batch system's stop, `kill`) unwinds like Ctrl-C: the Dask
    # cluster is closed and its worker processes end with this one. What is
    # done is in the point files already.
    raise KeyboardInterrupt(f"signal {signum}")


def run_stoppable(prog: str, body, stopped_message: str) -> int:
    """Runs body() for the command `prog` (sweep, whatifs): SIGTERM stops it
    as Ctrl-C does (exit 130, after `stopped_message`), and a SweepError is
    one line on stderr and exit 2."""
    old = None
    if threading.current_thread() is threading.main_thread():
        old = signal.signal(signal.SIGTERM, _terminate)
    try:
        return body()
    except SweepError as err:
        print(f"{prog}: {err}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:
        print(f"{prog}: {stopped_message}", file=sys.stderr)
        return 130
    finally:
        if old is not None:
            signal.signal(signal.SIGTERM, old)


def main(argv: list[str] | None = None) -> int:
    a = parse_args(argv)
    return run_stoppable("sweep", lambda: _main(a),
                         "stopped; the points done so far are kept, run the same command again to go on")


def _main(a: argparse.Namespace) -> int:
    t0 = time.monotonic()
    sw = load_sweep(a.file)
    overrides: list[tuple[str, Any]] = []
    for key in ("scene", "width", "height", "seed", "model"):
        if getattr(a, key) is not None:
            overrides.append((key, getattr(a, key)))
    overrides += [parse_set(s) for s in a.set]
    apply_overrides(sw, overrides)

    trailsim = find_trailsim(a.trailsim)
    local_binary = trailsim.is_file() and os.access(trailsim, os.X_OK)
    if not local_binary and not a.scheduler:
        raise SweepError(f"no trailsim binary at {trailsim}; build it first (./scripts/build.sh), or pass --trailsim")

    points = expand(sw)
    if local_binary:
        defaults = trailsim_json(trailsim, "config", "--defaults")
        if defaults:
            check_config_keys(points, defaults)
        models = discover_models(trailsim)
        bad = sorted({p["model"] for p in points} - set(models)) if models else []
        if bad:
            raise SweepError(f"model(s) {', '.join(bad)} not in `trailsim replay --help` ({', '.join(models)})")
    out = Path(a.out) if a.out else default_out(sw, points)
    out = out.resolve()
    labels = {p["id"]: point_label(p, sw) for p in points}
    traces = {p["trace_key"] for p in points}

    if a.dry_run:
        print(f"{sw.name}: {len(points)} points, {len(traces)} traces -> {out}")
        for p in points:
            print(f"  {p['id']}  {labels[p['id']]}  [{p['trace_key']}]")
        return EXIT_OK

    out.mkdir(parents=True, exist_ok=True)
    run_id = uuid.uuid4().hex
    write_plan(out, sw, points)

    done = {p["id"]: r for p in points if (r := point_done(out, p["id"], a.retry_failed))}
    todo = [p for p in points if p["id"] not in done]
    if a.max_points is not None:
        todo = todo[:a.max_points]
    need = sorted({p["trace_key"] for p in todo})
    ready, cap_jobs = {}, {}
    cores = os.cpu_count() or 1
    threads = a.threads if a.threads is not None else (0 if a.serial else 1 if a.scheduler
                                                       else max(1, cores // a.workers))
    first = {}
    for p in points:
        first.setdefault(p["trace_key"], p)
    for key in need:
        p = first[key]
        job = {"out": str(out), "key": key, "trace": p["trace"], "argv": capture_argv(str(trailsim), p, out, threads),
               "timeout": a.timeout, "attempts": 2}
        meta = T.read_json((out / p["trace"]).with_suffix(".json"))
        if (out / p["trace"]).is_file() and isinstance(meta, dict) and meta.get("ok"):
            ready[key] = {"ok": True, "key": key, "trace": p["trace"], "reused": True}
        else:
            cap_jobs[key] = job
    rep_jobs = [{"out": str(out), "point": p, "argv": replay_argv(str(trailsim), p, out),
                 "config_file": f"configs/{p['id']}.json", "run_id": run_id, "timeout": a.timeout, "attempts": 2}
                for p in todo]

    mode = "serial (in-process)" if a.serial else (f"Dask scheduler {a.scheduler}" if a.scheduler
                                                   else f"local Dask cluster, {a.workers} worker(s)")
    progress = Progress(len(points), len(done), len(cap_jobs))
    progress.line(f"{sw.name}: {len(points)} points ({len(done)} done before, {len(todo)} to run), "
                  f"{len(traces)} traces ({len(cap_jobs)} to capture), {mode} -> {out}")
    workers = 1
    if todo:
        if a.serial:
            run_serial(cap_jobs, rep_jobs, ready, progress, labels)
        else:
            client, cluster = None, None
            try:
                try:
                    client, cluster = make_client(a.workers, a.scheduler)
                except (OSError, TimeoutError) as err:
                    raise SweepError(f"cannot reach the Dask scheduler {a.scheduler}: {err}") from None
                workers = probe_workers(client, str(trailsim), out)
                progress.line(f"{workers} Dask worker(s) ready")
                run_dask(client, cap_jobs, rep_jobs, ready, progress, labels, run_id)
            finally:
                if client is not None:
                    client.close()
                if cluster is not None:
                    cluster.close()

    # The table, charts, sweep.json and report.html come from the point files,
    # whatever ran them (and whenever): a resumed sweep writes them all anew.
    summary = {"run_id": run_id, "mode": mode, "workers": workers, "ran_this_time": progress.ran,
               "captured_this_time": progress.captured, "command": a.command, "cwd": os.getcwd()}
    res = write_outputs(out, sw, points, summary, charts=not a.no_charts, log=progress.line, t0=t0)
    tables, charts = res["tables"], res["charts"]
    elapsed = time.monotonic() - t0
    n_ok, n_failed, n_pending = res["ok"], res["failed"], res["pending"]
    progress.line(f"done: {n_ok} ok, {n_failed} failed, {n_pending} not run; {progress.ran} point(s) and "
                  f"{progress.captured} capture(s) this time, {elapsed:.1f}s")
    for f in res["failures"]:
        print(f"FAILED: {f['label']}: {f['error']}", file=sys.stderr)
    print(f"output folder: {out}")
    for t in tables:
        print(f"table: {t}")
    for c in charts:
        print(f"chart: {c}")
    if res.get("report"):
        print(f"report: {res['report']}")
    if n_pending:
        print(f"{n_pending} point(s) not run yet: run the same command again to go on", file=sys.stderr)
        return EXIT_INCOMPLETE
    return EXIT_POINTS_FAILED if n_failed else EXIT_OK


def write_outputs(out: Path, sw: Sweep, points: list[dict], summary: dict | None = None, charts: bool = True,
                  log=None, t0: float | None = None) -> dict:
    """What a sweep writes once its points have run (or some of them): the
    table (from the point files in OUT/points), the charts, sweep.json (the
    counts, failures and `summary`: run id, mode, command; the seconds since
    the monotonic time `t0`, charts included) and report.html (sweep_report).
    Returns {"table", "tables", "charts", "report", "ok", "failed", "pending",
    "failures"}."""
    from trailsim_analysis import sweep_output as O
    from trailsim_analysis import sweep_report as R

    out = Path(out)
    log = log or (lambda text: print(f"sweep {text}", file=sys.stderr))
    labels = {p["id"]: point_label(p, sw) for p in points}
    records = {p["id"]: T.read_json(out / "points" / f"{p['id']}.json") for p in points}
    df = O.build_table(points, records, sw)
    tables = O.write_table(df, out)
    pngs = []
    if charts:
        units = O.stat_units(records.values())
        for spec in sw.charts:
            png, data = O.draw_chart(df, spec, sw, out / "charts", units)
            pngs.append(str(png))
            log(f"chart {png}")
            if data is not None and not data.empty:
                print(f"{spec['name']}: {spec['y']} by {spec['x']}", file=sys.stderr)
                print(data.to_string(), file=sys.stderr)
    n_ok = int((df["status"] == "ok").sum())
    n_failed = int((df["status"] == "failed").sum())
    n_pending = int((df["status"] == "pending").sum())
    failures = [{"point": r["point"], "label": labels[r["point"]], "error": r.get("error")}
                for r in records.values() if isinstance(r, dict) and r.get("status") == "failed"]
    summary = dict(summary or {})
    if t0 is not None:
        summary["elapsed_seconds"] = round(time.monotonic() - t0, 3)
    T.atomic_write_json(out / "sweep.json", {
        "format": "trailsim-sweep", "version": 1, "name": sw.name, **summary,
        "finished": _dt.datetime.now().isoformat(timespec="seconds"), "points": len(points), "ok": n_ok,
        "failed": n_failed, "pending": n_pending, "traces": len({p["trace_key"] for p in points}),
        "tables": [str(t) for t in tables], "charts": pngs, "report": str(out / R.REPORT_NAME),
        "failures": failures})
    report = None
    try:
        report = R.write_sweep_report(out)
        log(f"report {report}")
    except Exception as err:  # the table and charts are there: say so, do not lose the sweep's exit status
        print(f"sweep: writing {out / R.REPORT_NAME} failed: {type(err).__name__}: {err}", file=sys.stderr)
    return {"table": df, "tables": tables, "charts": pngs, "report": report, "ok": n_ok, "failed": n_failed,
            "pending": n_pending, "failures": failures}
