"""The ready-made what-ifs, all six on one scene, and one report over them.

    python -m trailsim_analysis whatifs [--scene S] [--width W --height H]
        [--workers N | --serial | --scheduler ADDRESS] [--out DIR] [--only a,b]
        [--report-only]

runs the sweeps of analysis/sweeps/ (memory_latency, rays_in_flight,
hash_placement, building_blocks, stack_entries) one after the other, each
through ``sweep.main`` into OUT/NAME/ (its table, charts and report.html),
then writes:

    OUT/whatifs.html   one self-contained page: per what-if its question, a
                       paragraph that reads its chart (readings.py, computed
                       from its table), the chart embedded, a link to its report
    OUT/whatifs.json   the same as data: per what-if its folder, status,
                       counts, seconds and reading

On a local Dask cluster (the default) the six sweeps share one cluster of
--workers processes; a trace that an earlier sweep of the same folder has
captured (same scene, ray type, method, blocks, resolution, seed) is linked
into the next sweep's traces/ instead of captured again. The same command run
again goes on where it stopped (every sweep skips its points that are done).
The main job's report links to OUT/whatifs.html with ``--whatifs OUT``.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import io
import os
import shlex
import shutil
import sys
import threading
import time
from pathlib import Path
from typing import Any

from trailsim_analysis import sweep as SW
from trailsim_analysis import sweep_tasks as T
from trailsim_analysis.binary import REPO_ROOT
from trailsim_analysis.files import atomic_write_text
from trailsim_analysis.htmlparts import CSS, esc, fmt_num, img_tag, table
from trailsim_analysis.scenes import scene_stem

#: The ready-made what-ifs, in the order they run and appear.
WHATIFS = ("memory_latency", "rays_in_flight", "hash_placement", "building_blocks", "stack_entries", "equal_cost")
REPORT_NAME = "whatifs.html"
SUMMARY_NAME = "whatifs.json"
SUMMARY_FORMAT = "trailsim-whatifs"
EXIT_OK, EXIT_POINTS_FAILED, EXIT_ERROR, EXIT_INCOMPLETE, EXIT_STOPPED = 0, 1, 2, 3, 130
SETTING_LABELS = {"cwd": "working folder", "elapsed_seconds": "elapsed (s, all what-ifs)",
                  "report_rewritten": "report written again",
                  "traces_linked": "traces linked from another what-if (not captured again)"}
STATUS_OF_RC = {0: "ok", 1: "some points failed", 2: "could not run", 3: "points left", 130: "stopped"}


class _Tee(io.TextIOBase):
    """stderr that is also kept (its end) so that a sweep's error can go
    into the report."""

    def __init__(self, stream, keep: int = 6000):
        self.stream, self.keep, self.buf = stream, keep, ""
        self.lock = threading.Lock()

    def write(self, s: str) -> int:
        with self.lock:
            self.buf = (self.buf + s)[-self.keep:]
        self.stream.write(s)
        return len(s)

    def flush(self) -> None:
        self.stream.flush()


def _error_of(text: str) -> str | None:
    """The sweep's own error line ("sweep: ..."), if it printed one."""
    lines = [ln.strip() for ln in text.splitlines() if ln.strip().startswith("sweep: ")]
    return lines[-1][len("sweep: "):] if lines else None


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog="python -m trailsim_analysis whatifs",
                                 description="Run the six ready-made what-ifs (analysis/sweeps/) on one scene and "
                                             "write one report over them (OUT/whatifs.html), with a reading of each "
                                             "chart computed from its numbers.")
    ap.add_argument("--scene", help="scene file (relative to here) or procedural name (default: the sweeps' own, "
                                    "the built-in scene)")
    ap.add_argument("--width", type=int, help="image width (default: the sweeps' own, 64)")
    ap.add_argument("--height", type=int, help="image height (default: the sweeps' own, 48)")
    ap.add_argument("--seed", type=int, help="ray seed (default: the sweeps' own, 1)")
    ap.add_argument("--model", help="replay model (default: the sweeps' own, cycle)")
    ap.add_argument("--out", help="output folder (default: out/whatifs/SCENE-WxH in the repository); each what-if "
                                  "goes into OUT/NAME/, and running again goes on where it stopped")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1,
                    help="worker processes of the local Dask cluster the six sweeps share (default: cores)")
    ap.add_argument("--scheduler", help="an existing Dask scheduler instead of a local cluster (sweep --scheduler)")
    ap.add_argument("--serial", action="store_true", help="run every task in this process, without Dask")
    ap.add_argument("--threads", type=int, help="--threads of each capture (default: cores / workers)")
    ap.add_argument("--only", help="comma list of what-ifs to run (default: all six: " + ", ".join(WHATIFS) + ")")
    ap.add_argument("--trailsim", help="trailsim binary (default: $TRAILSIM_BUILD_DIR/bin/trailsim or build/bin/trailsim)")
    ap.add_argument("--timeout", type=float, help="seconds one trailsim command may take (sweep --timeout)")
    ap.add_argument("--retry-failed", action="store_true", help="run again the points recorded as failed")
    ap.add_argument("--no-share-traces", action="store_true",
                    help="capture every sweep's traces itself instead of linking those another what-if in OUT has")
    ap.add_argument("--report-only", action="store_true",
                    help="run nothing: write OUT/whatifs.html again from the what-ifs' folders")
    argv = list(sys.argv[1:] if argv is None else argv)
    a = ap.parse_args(argv)
    a.command = "python -m trailsim_analysis whatifs " + shlex.join(argv)
    if a.workers < 1:
        ap.error("--workers must be at least 1")
    names = [n.strip() for n in a.only.split(",") if n.strip()] if a.only else list(WHATIFS)
    bad = [n for n in names if n not in WHATIFS]
    if bad or not names:
        ap.error(f"--only: unknown what-if(s) {', '.join(bad) or '(none given)'}; use {', '.join(WHATIFS)}")
    a.names = names
    return a


def overrides_of(a: argparse.Namespace) -> list[tuple[str, Any]]:
    return [(k, getattr(a, k)) for k in ("scene", "width", "height", "seed", "model") if getattr(a, k) is not None]


def expand(name: str, overrides: list[tuple[str, Any]]) -> list[dict]:
    """The points of ready-made sweep `name` with the command's overrides,
    as the sweep itself will make them."""
    sw = SW.load_sweep(name)
    SW.apply_overrides(sw, overrides)
    return SW.expand(sw)


def default_out(points: list[dict]) -> Path:
    scenes = sorted({scene_stem(p["scene"]) for p in points})
    res = sorted({f"{p['width']}x{p['height']}" for p in points})
    sc = SW._slug(scenes[0]) if len(scenes) == 1 else f"{len(scenes)}scenes"
    rs = res[0] if len(res) == 1 else f"{len(res)}res"
    return REPO_ROOT / "out" / "whatifs" / f"{sc}-{rs}"


def _trace_ok(trace: Path) -> dict | None:
    meta = T.read_json(trace.with_suffix(".json"))
    return meta if trace.is_file() and isinstance(meta, dict) and meta.get("ok") else None


def share_traces(out: Path, points: list[dict], dest: Path) -> int:
    """Links into DEST/traces/ the traces the points need that another
    what-if folder under OUT has captured already (the trace key names
    everything a trace depends on); the summary KEY.json follows the trace,
    both atomically. Returns how many were linked."""
    n = 0
    for rel in dict.fromkeys(p["trace"] for p in points):
        dst = dest / rel
        if _trace_ok(dst):
            continue
        for other in sorted(q for q in out.iterdir() if q.is_dir() and q.resolve() != dest.resolve()):
            src = other / rel
            meta = _trace_ok(src)
            if not meta:
                continue
            dst.parent.mkdir(parents=True, exist_ok=True)
            tmp = dst.with_name(f".{dst.name}.{os.getpid()}.tmp")
            try:
                if tmp.exists():
                    tmp.unlink()
                try:
                    os.link(src, tmp)
                except OSError:
                    shutil.copy2(src, tmp)
                os.replace(tmp, dst)
            finally:
                if tmp.exists():
                    tmp.unlink()
            T.atomic_write_json(dst.with_suffix(".json"), {**meta, "copied_from": str(src)})
            n += 1
            break
    return n


def sweep_argv(name: str, a: argparse.Namespace, folder: Path, scheduler: str | None, threads: int | None) -> list[str]:
    argv = [name, "--out", str(folder)]
    for k in ("scene", "width", "height", "seed", "model", "trailsim", "timeout"):
        v = getattr(a, k)
        if v is not None:
            argv += [f"--{k}", str(v)]
    if a.serial:
        argv.append("--serial")
    elif scheduler:
        argv += ["--scheduler", scheduler]
    else:
        argv += ["--workers", str(a.workers)]
    if threads is not None:
        argv += ["--threads", str(threads)]
    if a.retry_failed:
        argv.append("--retry-failed")
    return argv


# ---------------------------------------------------------------------------
# The combined report

def _rel(path: Path, base: Path) -> str:
    try:
        return os.path.relpath(path, base).replace(os.sep, "/")
    except ValueError:
        return str(path)


def what_if_entry(out: Path, run: dict) -> dict:
    """One what-if of the combined report: its folder's plan, counts, reading
    and charts (or why there are none)."""
    from trailsim_analysis import readings as RD
    from trailsim_analysis import sweep_report as R

    name = run["name"]
    folder = Path(run.get("folder") or out / name)
    e: dict[str, Any] = {"name": name, "folder": _rel(folder, out), "rc": run.get("rc"),
                         "seconds": run.get("seconds"), "error": run.get("error"), "description": "",
                         "points": 0, "ok": 0, "failed": 0, "pending": 0, "reading": None, "charts": [],
                         "report": None}
    try:
        sw = SW.load_sweep(name)
        e["description"] = sw.description
    except SW.SweepError:
        pass
    try:
        f = R.load_folder(folder)
    except R.SweepFolderError as err:
        e["status"] = STATUS_OF_RC.get(run.get("rc"), "not run") if run.get("rc") is not None else "not run"
        e["error"] = e["error"] or str(err)
        return e
    plan, df, summary = f["plan"], f["table"], f["summary"]
    e["description"] = plan.get("description") or e["description"]
    st = df["status"]
    e.update(points=len(df), ok=int((st == "ok").sum()), failed=int((st == "failed").sum()),
             pending=int((st == "pending").sum()))
    if e["seconds"] is None:
        e["seconds"] = summary.get("elapsed_seconds")
    rc = run.get("rc")
    if rc is None:
        rc = EXIT_INCOMPLETE if e["pending"] else EXIT_POINTS_FAILED if e["failed"] else EXIT_OK
    e["rc"] = rc
    e["status"] = STATUS_OF_RC.get(rc, f"exit {rc}")
    e["reading"] = RD.reading(name, df, plan.get("charts") or [])
    e["charts"] = [{"title": str(spec.get("title") or spec.get("name")), "png": _rel(png, out) if png else None}
                   for spec, png in R.chart_pngs(folder, plan)]
    if (folder / R.REPORT_NAME).is_file():
        e["report"] = _rel(folder / R.REPORT_NAME, out)
    e["scenes"] = sorted({str(s) for s in df["scene"].dropna()}) if "scene" in df.columns else []
    e["resolutions"] = sorted({f"{int(w)}x{int(h)}" for w, h in zip(df["width"], df["height"])}) \
        if "width" in df.columns else []
    return e


def write_combined(out: str | Path, runs: list[dict], settings: dict | None = None) -> Path:
    """OUT/whatifs.html and OUT/whatifs.json from the what-ifs' folders.
    `runs`: one dict per what-if, at least {"name"}; "folder" (default
    OUT/NAME), "rc", "seconds", "error" from the run when there was one."""
    from trailsim_analysis import sweep_report as R

    out = Path(out)
    settings = dict(settings or {})
    entries = [what_if_entry(out, r) for r in runs]
    scenes = sorted({s for e in entries for s in e.get("scenes", [])})
    res = sorted({r for e in entries for r in e.get("resolutions", [])})
    settings.setdefault("scene", ", ".join(scenes) or None)
    settings.setdefault("resolution", ", ".join(res) or None)
    title = f"What-ifs: {', '.join(scenes) or '?'} at {', '.join(res) or '?'}"

    bad = [e for e in entries if e["status"] != "ok"]
    if bad:
        status = '<div class="bad"><b>Not all what-ifs are complete</b><ul>' + "".join(
            f"<li><b>{esc(e['name'])}</b>: {esc(e['status'])}"
            + (f" ({e['failed']} failed point(s))" if e["failed"] else "")
            + (f" ({e['pending']} point(s) not run)" if e["pending"] else "")
            + (f"<br><code>{esc(e['error'])}</code>" if e.get("error") else "") + "</li>" for e in bad) + "</ul></div>"
    else:
        status = (f'<div class="ok"><b>All {len(entries)} what-ifs ok</b>: '
                  f"{sum(e['points'] for e in entries)} points.</div>")
    srows = [[esc(SETTING_LABELS.get(k, k)), f"<code>{esc(v)}</code>" if k == "command" else esc(v)]
             for k, v in settings.items() if v not in (None, "")]
    overview = table(["what-if", "what it asks", "points ok", "failed", "not run", "seconds", "report"],
                     ([f'<a href="#{esc(e["name"])}">{esc(e["name"])}</a>', esc(e["description"]),
                       fmt_num(e["ok"]), fmt_num(e["failed"]), fmt_num(e["pending"]),
                       fmt_num(e["seconds"]) if e["seconds"] is None else f"{float(e['seconds']):.1f}",
                       f'<a href="{esc(e["report"])}">{esc(e["report"])}</a>' if e["report"]
                       else '<span class="na">none</span>'] for e in entries), left=2)
    sections = []
    for e in entries:
        parts = [f'<h2 id="{esc(e["name"])}">{esc(e["name"])}</h2>',
                 f'<p class="sub">{esc(e["description"])}</p>' if e["description"] else ""]
        if e["reading"]:
            parts.append(f'<p class="reading">{esc(e["reading"])}</p>')
        else:
            parts.append(f'<p class="na">No results: {esc(e.get("error") or e["status"])}</p>')
        for c in e["charts"]:
            if c["png"]:
                parts.append(f"<h3>{esc(c['title'])}</h3>{img_tag(out / c['png'], c['title'])}")
            else:
                parts.append(f'<p class="na">{esc(c["title"])}: chart not drawn</p>')
        if e["report"]:
            parts.append(f'<p>The sweep\'s own report, with every point and its settings: '
                         f'<a href="{esc(e["report"])}">{esc(e["report"])}</a></p>')
        sections.append("\n".join(p for p in parts if p))
    body = [f"<h1>{esc(title)}</h1>",
            '<p class="sub">The ready-made what-ifs of analysis/sweeps/, each with its chart and a reading of it. '
            "The readings are generated from each sweep's table (readings.py), not written by hand.</p>",
            status, "<h2>Settings</h2>", table(["setting", "value"], srows, left=2),
            "<h2>The what-ifs</h2>", overview, *sections,
            f'<p class="sub">written {esc(_dt.datetime.now().isoformat(timespec="seconds"))} by trailsim_analysis</p>']
    doc = (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>{esc(title)}</title>'
           f"<style>{CSS}{R.EXTRA_CSS}</style></head><body>\n" + "\n".join(body) + "\n</body></html>\n")
    T.atomic_write_json(out / SUMMARY_NAME, {
        "format": SUMMARY_FORMAT, "version": 1, "written": _dt.datetime.now().isoformat(timespec="seconds"),
        "title": title, "settings": settings, "report": REPORT_NAME,
        "whatifs": [{k: v for k, v in e.items()} for e in entries]})
    return atomic_write_text(out / REPORT_NAME, doc)


def previous_runs(out: Path) -> dict[str, dict]:
    """What the last run said about each what-if (whatifs.json), for
    --report-only."""
    data = T.read_json(out / SUMMARY_NAME)
    if not isinstance(data, dict):
        return {}
    return {w["name"]: w for w in data.get("whatifs") or [] if isinstance(w, dict) and "name" in w}


# ---------------------------------------------------------------------------

def main(argv: list[str] | None = None) -> int:
    a = parse_args(argv)
    return SW.run_stoppable("whatifs", lambda: _main(a), "stopped; run the same command again to go on")


def _main(a: argparse.Namespace) -> int:
    t0 = time.monotonic()
    overrides = overrides_of(a)
    planned = {n: expand(n, overrides) for n in a.names}  # refuses a bad scene before anything runs
    out = Path(a.out) if a.out else default_out([p for pts in planned.values() for p in pts])
    out = out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    started = _dt.datetime.now().isoformat(timespec="seconds")
    runs: list[dict] = []
    mode = ("serial (in-process)" if a.serial else f"Dask scheduler {a.scheduler}" if a.scheduler
            else f"one local Dask cluster of {a.workers} worker(s), shared by the sweeps")
    settings = {"command": a.command, "cwd": os.getcwd(), "mode": mode, "started": started}

    if a.report_only:
        # The last run's settings (its command, mode, time) stay; this command is noted beside them.
        prev = previous_runs(out)
        last = T.read_json(out / SUMMARY_NAME)
        kept = dict((last or {}).get("settings") or {}) if isinstance(last, dict) else {}
        runs = [{"name": n, "folder": out / n, **{k: prev.get(n, {}).get(k) for k in ("rc", "seconds", "error")}}
                for n in a.names]
        kept = kept or {k: v for k, v in settings.items() if k != "started"}
        kept["report_rewritten"] = f"{started} by {a.command} (--report-only: nothing run)"
        report = write_combined(out, runs, kept)
        print(f"report: {report}")
        return EXIT_OK

    cluster = None
    scheduler = a.scheduler
    threads = a.threads
    stopped = False
    try:
        if not a.serial and not a.scheduler:
            from dask.distributed import Client  # noqa: F401 (fails early, in words, without dask)

            client, cluster = SW.make_client(a.workers, None)
            client.close()
            scheduler = cluster.scheduler_address
            if threads is None:
                threads = max(1, (os.cpu_count() or 1) // a.workers)
        for i, name in enumerate(a.names, 1):
            folder = out / name
            shared = 0 if a.no_share_traces else share_traces(out, planned[name], folder)
            print(f"whatifs [{time.monotonic() - t0:7.1f}s] {i}/{len(a.names)} {name} -> {folder}"
                  + (f" ({shared} trace(s) linked from the other what-ifs)" if shared else ""),
                  file=sys.stderr, flush=True)
            tee = _Tee(sys.stderr)
            s0 = time.monotonic()
            real = sys.stderr
            sys.stderr = tee
            try:
                rc = SW.main(sweep_argv(name, a, folder, scheduler, threads))
            finally:
                sys.stderr = real
            runs.append({"name": name, "folder": folder, "rc": rc, "seconds": round(time.monotonic() - s0, 2),
                         "error": _error_of(tee.buf) if rc in (EXIT_ERROR, EXIT_STOPPED) else None,
                         "traces_linked": shared})
            if rc == EXIT_STOPPED:
                stopped = True
                break
    except KeyboardInterrupt:
        stopped = True
    finally:
        if cluster is not None:
            cluster.close()
    for name in a.names[len(runs):]:
        runs.append({"name": name, "folder": out / name, "rc": None, "seconds": None, "error": "not run (stopped)"})
    elapsed = time.monotonic() - t0
    settings.update(finished=_dt.datetime.now().isoformat(timespec="seconds"), elapsed_seconds=round(elapsed, 1),
                    traces_linked=sum(r.get("traces_linked") or 0 for r in runs) if not a.no_share_traces else None)
    report = write_combined(out, runs, settings)
    print(f"whatifs: {len(runs)} what-if(s) in {elapsed:.1f}s -> {out}", file=sys.stderr)
    for r in runs:
        status = STATUS_OF_RC.get(r["rc"], f"exit {r['rc']}") if r["rc"] is not None else "not run"
        secs = "" if r["seconds"] is None else f"{r['seconds']:.1f}s"
        print(f"  {r['name']:<16} {status:<20} {secs}", file=sys.stderr)
    print(f"output folder: {out}")
    print(f"report: {report}")
    if stopped:
        return EXIT_STOPPED
    rcs = [r["rc"] for r in runs]
    for code in (EXIT_ERROR, EXIT_INCOMPLETE, EXIT_POINTS_FAILED):
        if code in rcs:
            return code
    return EXIT_OK
