"""The task functions of a sweep: plain functions that call the trailsim binary
through subprocess and write their result files atomically.

They are what a Dask worker runs (and what ``--serial`` runs in-process), so
this module imports nothing but the standard library: a worker needs only
``trailsim_analysis`` on its path, not pandas or matplotlib. Inputs and results
are plain dicts (JSON-able), never classes, so that they pickle the same way
to any worker.

Contract of both tasks:

* they never raise for a failure of trailsim (non-zero exit, no JSON, timeout,
  binary missing): they return ``{"ok": False, "error": ...}`` after
  ``attempts`` tries (the sweep passes 2: one retry);
* whatever they write lands under the sweep's output folder through
  :func:`atomic_write_json` (a temporary name in the same folder, then
  ``os.replace``), so a sweep killed at any moment leaves either the old file
  or the new one, never half of one;
* a capture whose trace and summary already exist is not run again (another
  worker or an earlier run made it).
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import socket
import subprocess
import tempfile
import time
from pathlib import Path

from trailsim_analysis.files import atomic_write_json, read_json  # noqa: F401 (the tasks' API)

POINT_FORMAT = "trailsim-sweep-point"
POINT_VERSION = 1
TRACE_META_FORMAT = "trailsim-sweep-trace"
#: Characters of stderr kept in a result (the end, where trailsim's error is).
STDERR_TAIL = 4000


def _now() -> str:
    return _dt.datetime.now().isoformat(timespec="milliseconds")


def _tail(text: str | bytes | None, n: int = STDERR_TAIL) -> str:
    if text is None:
        return ""
    if isinstance(text, bytes):
        text = text.decode(errors="replace")
    return text[-n:]


def _error_line(stderr: str) -> str:
    """trailsim's own error line (``trailsim: error: ...``), else the last line."""
    lines = [ln.strip() for ln in stderr.strip().splitlines() if ln.strip()]
    for ln in reversed(lines):
        if "error" in ln.lower():
            return ln
    return lines[-1] if lines else ""


def run_json(argv: list[str], timeout: float, cwd: str | None = None) -> dict:
    """Runs one trailsim command whose stdout must be one JSON object.
    Returns {"ok", "rc", "data", "error", "stderr", "seconds"}; never raises
    for the command's failure."""
    t0 = time.monotonic()
    try:
        p = subprocess.run(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, timeout=timeout, cwd=cwd)
    except FileNotFoundError as err:
        return {"ok": False, "rc": None, "data": None, "error": f"cannot start {argv[0]}: {err}", "stderr": "",
                "seconds": time.monotonic() - t0}
    except subprocess.TimeoutExpired as err:
        se = _tail(err.stderr)
        return {"ok": False, "rc": None, "data": None, "error": f"timed out after {timeout:g} s", "stderr": se,
                "seconds": time.monotonic() - t0}
    dt = time.monotonic() - t0
    se = _tail(p.stderr)
    if p.returncode != 0:
        msg = _error_line(p.stderr) or "(no message on stderr)"
        return {"ok": False, "rc": p.returncode, "data": None, "error": f"exit {p.returncode}: {msg}", "stderr": se,
                "seconds": dt}
    try:
        data = json.loads(p.stdout)
    except ValueError as err:
        return {"ok": False, "rc": 0, "data": None, "error": f"stdout is not JSON ({err})", "stderr": se,
                "seconds": dt}
    if not isinstance(data, dict):
        return {"ok": False, "rc": 0, "data": None, "error": "stdout is JSON but not an object", "stderr": se,
                "seconds": dt}
    return {"ok": True, "rc": 0, "data": data, "error": None, "stderr": se, "seconds": dt}


def nest(flat: dict) -> dict:
    """{"memory.latency": 400} -> {"memory": {"latency": 400}} (trailsim's
    configuration file is nested by component)."""
    out: dict = {}
    for path, value in flat.items():
        d = out
        parts = path.split(".")
        for p in parts[:-1]:
            d = d.setdefault(p, {})
        d[parts[-1]] = value
    return out


# ---------------------------------------------------------------------------

def capture_task(job: dict) -> dict:
    """Captures one trace (``trailsim capture ... -o OUT/traces/KEY.trace
    --json``) unless it is there already; writes OUT/traces/KEY.json (the
    capture's summary) after the trace.

    job: ``out`` (sweep folder), ``key``, ``trace`` (path relative to out),
    ``argv`` (the full command), ``timeout``, ``attempts``.
    Returns {"ok", "key", "trace", "reused", "attempts", "error", "seconds"}."""
    out = Path(job["out"])
    trace = out / job["trace"]
    meta_path = trace.with_suffix(".json")
    res = {"ok": False, "key": job["key"], "trace": job["trace"], "reused": False, "attempts": 0, "error": None,
           "seconds": 0.0, "host": socket.gethostname(), "pid": os.getpid()}
    meta = read_json(meta_path)
    if trace.is_file() and isinstance(meta, dict) and meta.get("ok"):
        res.update(ok=True, reused=True)
        return res
    trace.parent.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    r: dict = {}
    for attempt in range(1, int(job.get("attempts", 2)) + 1):
        res["attempts"] = attempt
        r = run_json(job["argv"], float(job.get("timeout", 3600)), cwd=str(out))
        if r["ok"] and not trace.is_file():
            r.update(ok=False, error=f"capture exited 0 but wrote no {trace.name}")
        if r["ok"]:
            break
    res["seconds"] = time.monotonic() - t0
    if r.get("ok"):
        res["ok"] = True
        atomic_write_json(meta_path, {"format": TRACE_META_FORMAT, "version": 1, "ok": True, "key": job["key"],
                                      "command": job["argv"], "created": _now(), "attempts": res["attempts"],
                                      "seconds": round(res["seconds"], 3), "summary": r["data"]})
    else:
        res["error"] = r.get("error") or "capture failed"
        res["stderr"] = r.get("stderr", "")
    return res


def replay_task(job: dict, capture: dict) -> dict:
    """Replays one point's trace with its configuration and writes the point
    file OUT/points/ID.json (status ok or failed, with the error), whatever
    happens. The configuration overrides go to OUT/configs/ID.json, which is
    passed as ``--config``.

    job: ``out``, ``point`` (the point's spec, see sweep.Point), ``argv``
    (the replay command without ``--config``), ``config_file`` (relative to
    out), ``run_id``, ``timeout``, ``attempts``. `capture` is capture_task's
    result for the point's trace: when it failed, the point is recorded as
    failed without running anything."""
    out = Path(job["out"])
    point = job["point"]
    rec = {"format": POINT_FORMAT, "version": POINT_VERSION, "point": point["id"], "status": "failed",
           "error": None, "attempts": 0, "run_id": job["run_id"], "started": _now(), "finished": None,
           "seconds": None, "host": socket.gethostname(), "pid": os.getpid(), "trace": point["trace"],
           "spec": point, "command": None, "stderr": None, "stats": None}
    t0 = time.monotonic()
    if not capture or not capture.get("ok"):
        rec["error"] = f"capture of {point['trace']} failed: {(capture or {}).get('error') or 'no result'}"
    else:
        cfg_path = out / job["config_file"]
        atomic_write_json(cfg_path, nest(point.get("config") or {}))
        argv = list(job["argv"]) + ["--config", str(cfg_path)]
        rec["command"] = argv
        r: dict = {}
        for attempt in range(1, int(job.get("attempts", 2)) + 1):
            rec["attempts"] = attempt
            r = run_json(argv, float(job.get("timeout", 3600)), cwd=str(out))
            if r["ok"]:
                break
        rec["stderr"] = r.get("stderr") or None
        if r.get("ok"):
            rec["status"], rec["stats"] = "ok", r["data"]
        else:
            rec["error"] = r.get("error") or "replay failed"
    rec["seconds"] = round(time.monotonic() - t0, 6)
    rec["finished"] = _now()
    atomic_write_json(out / "points" / f"{point['id']}.json", rec)
    return rec


def probe(trailsim: str, out: str) -> dict:
    """What a worker sees: whether it can run `trailsim` and write into `out`
    (run on every worker before a sweep starts, so that a cluster whose
    workers lack the binary or the shared folder fails at once, in words)."""
    res = {"host": socket.gethostname(), "pid": os.getpid(), "ok": True, "problems": []}
    if not os.access(trailsim, os.X_OK):
        res["ok"] = False
        res["problems"].append(f"no executable trailsim at {trailsim}")
    try:
        Path(out).mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".probe.", dir=out)
        os.close(fd)
        os.unlink(tmp)
    except OSError as err:
        res["ok"] = False
        res["problems"].append(f"cannot write into {out}: {err}")
    return res
