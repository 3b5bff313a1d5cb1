"""The paper-shaped results table (issue 16): for each preset, per scene and
ray type, the stack method's M rays/s, then each other method's difference
from it in percent, averaged over the scene's views with each view shown.

Binder and Keller (HPG 2016) measured their table on a GPU (GeForce GTX
Titan X) over "various practical camera positions"; here each preset
(`trailsim config --presets`) is replayed on the same traces. Runs are
planned so that every capture (scene, view, ray type, method) is made once
and replayed in every preset before its trace is deleted: captures cost the
most disk, replays the most time. Results are kept in OUT/results/ and a run
started again skips what is done.

Where a GPU check has run (`cuda/gpu_check.sh`, its `gpu_check.json` copied
to cuda/results/*.json), its measured rays/s per scene, ray type and method
are shown beside the model's presets, with the GPU, its image size and its
camera (the check's own automatic camera), which need not be the table's.
"""

from __future__ import annotations

import argparse
import csv
import glob
import io
import json
import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

from trailsim_analysis import binary, files, htmlparts
from trailsim_analysis.htmlparts import esc
from trailsim_analysis.scenes import looks_like_path, scene_stem

METHODS = ("stack", "restart", "parent", "hash")
RAY_TYPES = ("primary", "shadow", "diffuse")
#: The scenes of the shared library that the paper also used, and the
#: procedural hairball as a stand-in for its hairball.
DEFAULT_SCENES = ("armadillo", "conference", "dragon", "buddha", "hairball")
HASH_BLOCKS = "uncle,grand_uncle,postponed"
#: A difference from the stack within this many percent is called a tie.
TIE_PCT = 0.5


class TableError(Exception):
    """Bad arguments or input: the message says what is wrong (exit 2)."""


# --- Scenes and views --------------------------------------------------------

def resolve_scene(name: str, scene_dir: Path) -> str:
    """A scene name of the shared library (conference -> DIR/conference.glb),
    a file, or a procedural scene name as it is."""
    if looks_like_path(name):
        p = Path(name).expanduser()
        if not p.is_file():
            raise TableError(f"scene file {name!r} not found")
        return str(p.resolve())
    cand = scene_dir / f"{name}.glb"
    if cand.is_file():
        return str(cand)
    return name  # procedural (hairball, default, deep:levels=N, ...): trailsim says when it is not


def parse_camera(text: str) -> list[float]:
    parts = text.split(",")
    if len(parts) != 10:
        raise TableError(f"camera {text!r}: 10 numbers wanted (eye x,y,z, target x,y,z, up x,y,z, fov)")
    try:
        return [float(x) for x in parts]
    except ValueError:
        raise TableError(f"camera {text!r}: not numbers") from None


def pick_views(info: dict | None, want: str, explicit: list[tuple[str, list[float]]]) -> tuple[list[dict], str]:
    """The views to run on one scene, each {"name", "camera" (None: the
    automatic camera, passed as no --camera), "inside"}, and a note.

    `want` is "all" (every view `trailsim info --json` lists under "views";
    a trailsim without named views gives the automatic one, said in the
    note), "auto", or a comma list of view names (and "auto")."""
    listed = (info or {}).get("views") if isinstance(info, dict) else None
    views: list[dict] = []
    note = ""
    if want == "all":
        if isinstance(listed, list) and listed:
            views = [{"name": str(v["name"]), "camera": v["name"], "inside": bool(v.get("inside", False)),
                      "source": v.get("source", "")} for v in listed if isinstance(v, dict) and "name" in v]
        else:
            views = [{"name": "auto", "camera": None, "inside": False, "source": "trailsim's automatic camera"}]
            note = "this trailsim lists no named views (info --json has no 'views'): the automatic camera only"
    else:
        names = [n.strip() for n in want.split(",") if n.strip()]
        known = {str(v["name"]): v for v in listed} if isinstance(listed, list) else {}
        for n in names:
            if n == "auto":
                views.append({"name": "auto", "camera": None, "inside": False, "source": "trailsim's automatic camera"})
            elif n in known:
                views.append({"name": n, "camera": n, "inside": bool(known[n].get("inside", False)),
                              "source": known[n].get("source", "")})
            elif not known:
                # No list to check against: trailsim itself refuses an unknown name.
                views.append({"name": n, "camera": n, "inside": False, "source": ""})
            else:
                raise TableError(f"view {n!r} is not one of this scene's views ({', '.join(known)}), nor auto")
    for label, cam in explicit:
        views.append({"name": label, "camera": ",".join(repr(x) for x in cam), "inside": False,
                      "source": "given with --camera"})
    if not views:
        raise TableError("no views to run")
    return views, note


# --- The GPU check's timings --------------------------------------------------

def read_gpu_results(paths: list[str]) -> tuple[dict[tuple[str, str, str], dict], list[str]]:
    """Measured GPU rays/s from gpu_check.json files (cuda/gpu_check.sh,
    format trailsim-gpu-check version 2: "timing" holds one entry per scene,
    its "result" trailsim_cuda_bench's JSON with a run per method and ray
    type): per (scene stem, ray type, method) the timing kernel's mean
    rays_per_second, with the best launch's, the device, image size, camera
    and file; later files win. Returns them and notes on what was skipped (a
    scene whose bench failed or ran out of time, a file that is not a GPU
    check)."""
    out: dict[tuple[str, str, str], dict] = {}
    notes: list[str] = []
    for path in sorted(paths):
        j = files.read_json(path)
        if not isinstance(j, dict) or j.get("format") != "trailsim-gpu-check" or not isinstance(j.get("timing"), list):
            notes.append(f"{path}: not a gpu_check.json of format trailsim-gpu-check (no 'timing' list): skipped")
            continue
        if j.get("version") != 2:
            notes.append(f"{path}: gpu_check.json version {j.get('version')}, this reader knows version 2: skipped")
            continue
        for t in j["timing"]:
            if not isinstance(t, dict):
                continue
            scene = scene_stem(str(t.get("scene", "")))
            res = t.get("result") if isinstance(t.get("result"), dict) else None
            if res is None or not isinstance(res.get("runs"), list):
                notes.append(f"{path}: {scene}: no timing ({t.get('skipped') or t.get('error') or 'the bench failed'})")
                continue
            for r in res["runs"]:
                if not isinstance(r, dict):
                    continue
                key = (scene, str(r.get("ray_type", "")), str(r.get("method", "")))
                tm = r.get("timing") if isinstance(r.get("timing"), dict) else {}
                rps = htmlparts.finite(tm.get("rays_per_second"))
                if rps is None or rps <= 0:
                    notes.append(f"{path}: {' '.join(key)}: no timing ({r.get('refused') or 'none reported'})")
                    continue
                dev = r.get("device") if isinstance(r.get("device"), dict) else {}
                out[key] = {"rays_per_second": rps, "best_rays_per_second": htmlparts.finite(tm.get("best_rays_per_second")),
                            "device": dev.get("name") or j.get("nvidia_smi") or "", "file": path,
                            "width": res.get("width", t.get("width")), "height": res.get("height", t.get("height")),
                            "camera": res.get("camera", t.get("camera")), "arch": j.get("arch"),
                            "commit": j.get("commit"), "equal_to_host": r.get("equal_to_host")}
    return out, notes


# --- Planning and running -------------------------------------------------------

def run_key(scene: str, view: str, ray: str, method: str) -> str:
    return "-".join(x.replace("/", "_").replace(":", "_").replace("=", "_") for x in (scene_stem(scene), view, ray,
                                                                                    method))


def plan(scenes: list[tuple[str, list[dict]]], rays: list[str], methods: list[str], presets: list[str]) -> list[dict]:
    """One capture job per (scene, view, ray type, method), each with the
    presets it is replayed in."""
    jobs = []
    for scene, views in scenes:
        for v in views:
            for ray in rays:
                for m in methods:
                    jobs.append({"scene": scene, "view": v["name"], "camera": v["camera"], "ray_type": ray,
                                 "method": m, "key": run_key(scene, v["name"], ray, m), "presets": list(presets)})
    return jobs


def _run(argv: list[str], log: Path) -> tuple[int, str]:
    with open(log, "w") as err:
        p = subprocess.run(argv, stdout=subprocess.PIPE, stderr=err, text=True)
    return p.returncode, p.stdout


def do_job(job: dict, a: argparse.Namespace, out: Path) -> dict:
    """Captures the trace (unless every replay of it is done), replays it in
    each preset, deletes the trace. Returns {"key", "ok", "errors", "seconds"}."""
    t0 = time.monotonic()
    res_dir, tr_dir, log_dir = out / "results", out / "traces", out / "logs"
    todo = [p for p in job["presets"] if files.read_json(res_dir / f"{job['key']}-{p}.json") is None]
    errors = []
    if todo:
        trace = tr_dir / f"{job['key']}.trace"
        cap = [str(a.trailsim), "capture", job["scene"], "--rays", job["ray_type"], "--method", job["method"],
               "--width", str(a.width), "--height", str(a.height), "--spp", str(a.spp), "--threads", str(a.threads),
               "--build-threads", str(a.threads), "-o", str(trace), "--json"]
        if job["method"] == "hash":
            cap += ["--blocks", HASH_BLOCKS]
        if job["camera"] is not None:
            cap += ["--camera", str(job["camera"])]
        rc, stdout = (0, "") if trace.is_file() and (tr_dir / f"{job['key']}.json").is_file() else \
            _run(cap, log_dir / f"{job['key']}.capture.stderr.txt")
        if rc != 0:
            errors.append(f"capture failed (exit {rc}): see logs/{job['key']}.capture.stderr.txt")
        else:
            if stdout:
                files.atomic_write_text(tr_dir / f"{job['key']}.json", stdout)
            for p in todo:
                rep = [str(a.trailsim), "replay", str(trace), "--model", a.model, "--preset", p, "--json", "--quiet"]
                rc, stdout = _run(rep, log_dir / f"{job['key']}-{p}.replay.stderr.txt")
                if rc != 0:
                    errors.append(f"replay in {p} failed (exit {rc}): see logs/{job['key']}-{p}.replay.stderr.txt")
                    continue
                try:
                    j = json.loads(stdout)
                except ValueError:
                    errors.append(f"replay in {p}: not JSON")
                    continue
                j["paper_table"] = {k: job[k] for k in ("scene", "view", "camera", "ray_type", "method")}
                j["paper_table"]["preset"] = p
                files.atomic_write_json(res_dir / f"{job['key']}-{p}.json", j)
        if not errors and not a.keep_traces:
            trace.unlink(missing_ok=True)
    return {"key": job["key"], "ok": not errors, "errors": errors, "seconds": time.monotonic() - t0}


# --- The table -----------------------------------------------------------------

def mrays(result: dict) -> float | None:
    t = result.get("throughput") if isinstance(result, dict) else None
    v = htmlparts.finite(t.get("rays_per_second")) if isinstance(t, dict) else None
    return None if v is None else v / 1e6


def build_table(results: list[dict], presets: list[str], methods: list[str], gpu: dict) -> list[dict]:
    """Rows: per preset, scene, ray type, one per view and one 'mean' row
    (the stack's M rays/s averaged over the views, and each method's
    difference from the stack averaged over the views' differences). A
    GPU measurement for that scene, ray type and method gives 'gpu_*' columns."""
    by: dict[tuple, dict[str, float | None]] = {}
    order: list[tuple] = []
    for r in results:
        pt = r.get("paper_table", {})
        k = (pt.get("preset"), scene_stem(str(pt.get("scene"))), pt.get("ray_type"), pt.get("view"))
        if k not in by:
            by[k] = {}
            order.append(k)
        by[k][pt.get("method")] = mrays(r)
    others = [m for m in methods if m != "stack"]
    rows = []
    groups: dict[tuple, list[dict]] = {}
    for k in order:
        preset, scene, ray, view = k
        d = by[k]
        stack = d.get("stack")
        row = {"preset": preset, "scene": scene, "ray_type": ray, "view": view, "stack_mrays": stack}
        for m in others:
            v = d.get(m)
            row[f"{m}_mrays"] = v
            row[f"{m}_pct"] = None if v is None or not stack else 100.0 * (v / stack - 1.0)
        groups.setdefault((preset, scene, ray), []).append(row)
    for p in presets:
        for (preset, scene, ray), vrows in groups.items():
            if preset != p:
                continue
            mean = {"preset": preset, "scene": scene, "ray_type": ray, "view": "mean", "views": len(vrows)}

            def avg(col: str) -> float | None:
                xs = [r[col] for r in vrows if r.get(col) is not None]
                return sum(xs) / len(xs) if xs and len(xs) == len(vrows) else None

            mean["stack_mrays"] = avg("stack_mrays")
            for m in others:
                mean[f"{m}_mrays"] = avg(f"{m}_mrays")
                mean[f"{m}_pct"] = avg(f"{m}_pct")
            g_stack = gpu.get((scene, ray, "stack"))
            if g_stack:
                mean["gpu_stack_mrays"] = g_stack["rays_per_second"] / 1e6
                for m in others:
                    g = gpu.get((scene, ray, m))
                    mean[f"gpu_{m}_pct"] = None if not g else 100.0 * (g["rays_per_second"] / g_stack["rays_per_second"] - 1)
                mean["gpu_device"] = g_stack["device"]
                mean["gpu_size"] = f"{g_stack.get('width')}x{g_stack.get('height')}"
                mean["gpu_camera"] = g_stack.get("camera")
            rows.append(mean)
            rows.extend(vrows)
    return rows


def csv_text(rows: list[dict], methods: list[str]) -> str:
    others = [m for m in methods if m != "stack"]
    cols = ["preset", "scene", "ray_type", "view", "stack_mrays"] + [f"{m}_pct" for m in others] + \
           [f"{m}_mrays" for m in others] + ["gpu_stack_mrays"] + [f"gpu_{m}_pct" for m in others] + \
           ["gpu_device", "gpu_size", "gpu_camera"]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({c: ("" if r.get(c) is None else (f"{r[c]:.4f}" if isinstance(r.get(c), float) else r[c]))
                    for c in cols})
    return buf.getvalue()


def _pct(x: Any) -> str:
    v = htmlparts.finite(x)
    return '<span class="na">n/a</span>' if v is None else f"{v:+.1f}%"


def ranking_text(rows: list[dict], preset: str, methods: list[str]) -> str:
    """Per preset, how the methods rank against the stack on the mean rows,
    against the paper's (hash faster than the stack everywhere, parent-link
    slower)."""
    means = [r for r in rows if r["preset"] == preset and r["view"] == "mean"]
    if not means:
        return "no results."
    parts = []
    for m in (x for x in methods if x != "stack"):
        vals = [r.get(f"{m}_pct") for r in means if r.get(f"{m}_pct") is not None]
        if not vals:
            continue
        faster = sum(1 for v in vals if v > TIE_PCT)
        ties = sum(1 for v in vals if abs(v) <= TIE_PCT)
        parts.append(f"{m} is faster than the stack in {faster} of {len(vals)} scene and ray type pairs"
                     + (f" and within {TIE_PCT}% of it in {ties}" if ties else "")
                     + f" (from {min(vals):+.1f}% to {max(vals):+.1f}%)")
    paper = []
    hv = [r.get("hash_pct") for r in means if r.get("hash_pct") is not None]
    pv = [r.get("parent_pct") for r in means if r.get("parent_pct") is not None]
    if hv:
        paper.append("agrees with the paper on hash (faster than the stack everywhere)" if all(v > 0 for v in hv)
                     else "differs from the paper on hash (the paper has it faster than the stack everywhere)")
    if pv:
        paper.append("agrees on parent-link (slower)" if all(v < 0 for v in pv)
                     else "differs on parent-link (the paper has it slower)")
    return "; ".join(parts) + (". The ranking " + " and ".join(paper) + "." if paper else ".")


def html_text(rows: list[dict], presets: list[dict], methods: list[str], settings: dict, notes: list[str],
              failures: list[dict]) -> str:
    others = [m for m in methods if m != "stack"]
    out = [f"<!doctype html><html><head><meta charset='utf-8'><title>trailsim: paper-shaped table</title>"
           f"<style>{htmlparts.CSS}</style></head><body>",
           "<h1>Methods against the stack, per preset</h1>",
           "<p class='sub'>As Binder and Keller's results table (HPG 2016): per scene and ray type the stack's "
           "M rays/s, then each method's difference from the stack in percent; the first row of each scene and ray "
           "type is the mean over its views (of the stack's M rays/s, and of the per-view differences), the rows "
           "below it the views. Rays per second are the model's: rays per cycle x unit.clock_mhz x unit.count "
           "of the preset.</p>",
           "<h2>Settings</h2>",
           htmlparts.table(["setting", "value"], [[esc(k), esc(v)] for k, v in settings.items()])]
    if notes:
        out.append("<ul>" + "".join(f"<li>{esc(n)}</li>" for n in notes) + "</ul>")
    if failures:
        out.append("<div class='bad'>" + "<br>".join(esc(f"{f['key']}: {'; '.join(f['errors'])}") for f in failures)
                   + "</div>")
    for p in presets:
        name = p["name"]
        prow = [r for r in rows if r["preset"] == name]
        has_gpu = any("gpu_stack_mrays" in r for r in prow)
        out.append(f"<h2>Preset {esc(name)}</h2><p class='sub'>{esc(p.get('description', ''))}</p>")
        out.append(f"<p>{esc(ranking_text(rows, name, methods))}</p>")
        head = ["scene", "ray type", "view", "stack M rays/s"] + [f"{m} vs stack" for m in others]
        if has_gpu:
            head += ["GPU stack M rays/s (measured)"] + [f"GPU {m} vs stack" for m in others]
        body = []
        for r in prow:
            mean = r["view"] == "mean"
            cells = [esc(r["scene"]) if mean else "", esc(r["ray_type"]) if mean else "",
                     f"<b>mean of {r.get('views', 0)}</b>" if mean else esc(r["view"]),
                     htmlparts.fmt_num(r.get("stack_mrays"), 1)] + [_pct(r.get(f"{m}_pct")) for m in others]
            if has_gpu:
                if mean and "gpu_stack_mrays" in r:
                    cells += [htmlparts.fmt_num(r["gpu_stack_mrays"], 1) + f" <span class='na'>({esc(r.get('gpu_device'))}, "
                              f"{esc(r.get('gpu_size'))}, camera {esc(r.get('gpu_camera'))})</span>"]
                    cells += [_pct(r.get(f"gpu_{m}_pct")) for m in others]
                else:
                    cells += [""] * (1 + len(others))
            body.append(cells)
        out.append(htmlparts.table(head, body, left=3))
        if p.get("unsourced"):
            out.append("<p>Not from a published figure in this preset:</p><ul>" +
                       "".join(f"<li>{esc(u)}</li>" for u in p["unsourced"]) + "</ul>")
    out.append("</body></html>")
    return "\n".join(out)


def write_outputs(out: Path, rows: list[dict], presets: list[dict], methods: list[str], settings: dict,
                  notes: list[str], failures: list[dict]) -> tuple[Path, Path]:
    c = files.atomic_write_text(out / "paper_table.csv", csv_text(rows, methods))
    h = files.atomic_write_text(out / "paper_table.html", html_text(rows, presets, methods, settings, notes, failures))
    return c, h


# --- Main -------------------------------------------------------------------------

def parse_args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog="scripts/paper_table.sh",
                                 description="The paper-shaped table: per preset, scene and ray type, the stack's M "
                                             "rays/s and each other method's difference from it, over the views.")
    ap.add_argument("--out", required=True, help="output folder (results/, logs/, paper_table.csv, paper_table.html)")
    ap.add_argument("--preset", action="append", help="a preset (trailsim config --presets); may repeat or be a comma "
                                                      "list (default: every shipped preset)")
    ap.add_argument("--scenes", default=",".join(DEFAULT_SCENES),
                    help="comma list: shared-library names (conference), files, or procedural names "
                         f"(default: {','.join(DEFAULT_SCENES)})")
    ap.add_argument("--views", default="all", help="all (every view `trailsim info --json` lists), auto, or a comma "
                                                   "list of view names, SCENE/NAME for one scene's only (default: all)")
    ap.add_argument("--camera", action="append", default=[], metavar="[SCENE/]LABEL=EX,EY,EZ,TX,TY,TZ,UX,UY,UZ,FOV",
                    help="an explicit camera, run as a view named LABEL on every scene (on SCENE only, by its name "
                         "or file stem, with SCENE/); may repeat")
    ap.add_argument("--rays", default=",".join(RAY_TYPES), help="comma list of ray types (default: all three)")
    ap.add_argument("--methods", default=",".join(METHODS), help="comma list; the stack must be one")
    ap.add_argument("--width", type=int, default=1024)
    ap.add_argument("--height", type=int, default=768)
    ap.add_argument("--spp", type=int, default=1, help="rays per pixel (default 1)")
    ap.add_argument("--model", default="cycle", help="replay model (default cycle; the sampled model needs units "
                                                     "of rays much larger than the presets' thousands of slots)")
    ap.add_argument("--jobs", type=int, default=1, help="captures run at once (default 1)")
    ap.add_argument("--threads", type=int, default=1, help="host threads per capture (default 1)")
    ap.add_argument("--scene-dir", default=str(binary.REPO_ROOT.parent / "shared" / "scenes"),
                    help="where shared-library scene names are looked up (default ../shared/scenes)")
    ap.add_argument("--gpu-results", default=str(binary.REPO_ROOT / "cuda" / "results" / "*.json"),
                    help="glob of gpu_check.json files whose measured rays/s are shown beside the model "
                         "(default cuda/results/*.json)")
    ap.add_argument("--keep-traces", action="store_true", help="keep the traces in OUT/traces/")
    ap.add_argument("--report-only", action="store_true", help="write the table from OUT/results/, run nothing")
    ap.add_argument("--trailsim", help="the trailsim binary (default build/bin/trailsim)")
    return ap.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    try:
        a = parse_args(argv)
        a.argv = list(sys.argv[1:] if argv is None else argv)
        return _main(a)
    except TableError as e:
        print(f"paper_table: error: {e}", file=sys.stderr)
        return 2


def _main(a: argparse.Namespace) -> int:
    a.trailsim = binary.find_trailsim(a.trailsim)
    if not a.trailsim.is_file():
        raise TableError(f"no trailsim binary at {a.trailsim} (build it, or pass --trailsim)")
    out = Path(a.out)
    for d in ("results", "traces", "logs"):
        (out / d).mkdir(parents=True, exist_ok=True)
    methods = [m.strip() for m in a.methods.split(",") if m.strip()]
    if "stack" not in methods or any(m not in METHODS for m in methods):
        raise TableError(f"--methods {a.methods!r}: a comma list of {', '.join(METHODS)}, the stack among them")
    rays = [r.strip() for r in a.rays.split(",") if r.strip()]
    if any(r not in RAY_TYPES for r in rays):
        raise TableError(f"--rays {a.rays!r}: a comma list of {', '.join(RAY_TYPES)}")
    shipped = binary.trailsim_json(a.trailsim, "config", "--presets", "--json")
    if not isinstance(shipped, list):
        raise TableError("this trailsim has no presets (trailsim config --presets --json failed)")
    by_name = {p["name"]: p for p in shipped}
    want = [x.strip() for p in (a.preset or [",".join(by_name)]) for x in p.split(",") if x.strip()]
    unknown = [p for p in want if p not in by_name]
    if unknown:
        raise TableError(f"unknown preset(s) {', '.join(unknown)}: known {', '.join(by_name)}")
    explicit: list[tuple[str | None, str, list[float]]] = []
    for c in a.camera:
        label, _, cam = c.partition("=")
        if not cam or not label:
            raise TableError(f"--camera {c!r}: [SCENE/]LABEL=ex,ey,ez,tx,ty,tz,ux,uy,uz,fov")
        only, _, name = label.rpartition("/")
        explicit.append((only or None, name, parse_camera(cam)))
    notes: list[str] = []
    scenes = []
    for s in [x.strip() for x in a.scenes.split(",") if x.strip()]:
        scene = resolve_scene(s, Path(a.scene_dir))
        # --views entries SCENE/NAME are this scene's only; plain names every scene's.
        want_views = a.views
        if a.views != "all":
            names = []
            for v in (x.strip() for x in a.views.split(",") if x.strip()):
                only, _, name = v.rpartition("/")
                if only in ("", s, scene_stem(scene)):
                    names.append(name)
            want_views = ",".join(names)
        info = None if want_views == "auto" else binary.trailsim_json(a.trailsim, "info", scene, "--json")
        mine = [(n, c) for only, n, c in explicit if only in (None, s, scene_stem(scene))]
        views, note = pick_views(info, want_views, mine)
        if note:
            notes.append(f"{scene_stem(scene)}: {note}")
        scenes.append((scene, views))
    jobs = plan(scenes, rays, methods, want)
    failures = []
    t0 = time.monotonic()
    if not a.report_only:
        print(f"paper_table: {len(jobs)} captures, {len(jobs) * len(want)} replays into {out}", file=sys.stderr)
        done = 0
        with ThreadPoolExecutor(max_workers=max(1, a.jobs)) as ex:
            for r in ex.map(lambda j: do_job(j, a, out), jobs):
                done += 1
                state = "ok" if r["ok"] else "FAILED " + "; ".join(r["errors"])
                print(f"paper_table [{time.monotonic() - t0:7.0f}s] {done}/{len(jobs)} {r['key']}: {state} "
                      f"({r['seconds']:.0f}s)", file=sys.stderr)
                if not r["ok"]:
                    failures.append(r)
    results = [j for j in (files.read_json(p) for p in sorted(glob.glob(str(out / "results" / "*.json"))))
               if isinstance(j, dict) and isinstance(j.get("paper_table"), dict)
               and j["paper_table"].get("preset") in want]
    gpu, gnotes = read_gpu_results(glob.glob(a.gpu_results))
    notes += gnotes
    if not gpu:
        notes.append(f"no measured GPU column: no gpu_check.json with timings matches {a.gpu_results}")
    rows = build_table(results, want, methods, gpu)
    settings = {"presets": ", ".join(want), "scenes": ", ".join(f"{scene_stem(s)} ({', '.join(v['name'] for v in vs)})"
                                                               for s, vs in scenes),
                "ray types": ", ".join(rays), "methods": ", ".join(methods),
                "hash blocks": HASH_BLOCKS, "image": f"{a.width}x{a.height}, {a.spp} spp", "model": a.model,
                "trailsim": str(a.trailsim), "command": " ".join(["scripts/paper_table.sh"] + a.argv)}
    c, h = write_outputs(out, rows, [by_name[p] for p in want], methods, settings, notes, failures)
    print(f"paper_table: {c}\npaper_table: {h}", file=sys.stderr)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
