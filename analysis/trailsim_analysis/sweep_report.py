"""The report of one sweep: OUT/report.html, one self-contained file (charts
embedded as base64 PNG, like report.py's), made from what the sweep wrote
into its output folder and nothing else:

* plan.json (required): name, description, fixed values, axes, charts;
* table.parquet (or table.csv): one row per point;
* sweep.json (optional): the last run's command, mode, elapsed time;
* charts/NAME.png and NAME.csv.

Order: name and description, status (failed and pending points), the
settings (command, scene, resolution, model, fixed values, axes), the reading
(readings.py: generated from the table), the charts, one row per point with
the statistics the charts draw, the failed points with their errors, and the
files. ``sweep.py`` writes it after every run, a resumed one too; ``python -m
trailsim_analysis sweep-report OUT`` writes it again from the folder.
"""

from __future__ import annotations

import datetime as _dt
from pathlib import Path
from typing import Any

import pandas as pd

from trailsim_analysis import readings as RD
from trailsim_analysis import stats as S
from trailsim_analysis import sweep_output as O
from trailsim_analysis.files import atomic_write_text, read_json
from trailsim_analysis.htmlparts import CSS, esc, fmt_num, img_tag, table

REPORT_NAME = "report.html"
EXTRA_CSS = """
.reading{background:#f4f7fb;border-left:6px solid #4a78b5;padding:.6em 1em;line-height:1.45}
.pending{background:#fff8e1;border-left:6px solid #e0a800;padding:.5em 1em}
code{font-size:.9em} td code{white-space:pre-wrap}
"""


class SweepFolderError(Exception):
    """The folder is not a sweep's output (no plan.json or no table)."""


def load_folder(out: str | Path) -> dict:
    """{"plan", "table" (DataFrame), "summary" (sweep.json or {}), "out"} of a
    sweep's output folder."""
    out = Path(out)
    plan = read_json(out / "plan.json")
    if not isinstance(plan, dict) or plan.get("format") != "trailsim-sweep-plan":
        raise SweepFolderError(f"{out}: no sweep here (plan.json missing or not a sweep plan)")
    if (out / "table.parquet").is_file():
        df = O.read_table(out, "parquet")
    elif (out / "table.csv").is_file():
        df = O.read_table(out, "csv")
    else:
        raise SweepFolderError(f"{out}: the sweep has no table yet (table.parquet); run it first")
    summary = read_json(out / "sweep.json")
    return {"out": out, "plan": plan, "table": df, "summary": summary if isinstance(summary, dict) else {}}


def chart_pngs(out: Path, plan: dict) -> list[tuple[dict, Path | None]]:
    """(chart spec, its PNG or None when not drawn) for each chart of the plan."""
    res = []
    for spec in plan.get("charts") or []:
        png = out / "charts" / f"{spec.get('name') or plan.get('name')}.png"
        res.append((spec, png if png.is_file() else None))
    return res


def statistics(plan: dict) -> list[str]:
    """The statistics the charts draw (each y, "A / B" included), in order:
    the main statistic first."""
    ys: list[str] = []
    for spec in plan.get("charts") or []:
        for y in O._as_list(spec.get("y")):
            if str(y) not in ys:
                ys.append(str(y))
    return ys or ["cycles_per_ray"]


def _present(v: Any) -> bool:
    return v is not None and not (isinstance(v, float) and pd.isna(v))


def axis_text(df: pd.DataFrame, idx, axis: dict) -> str:
    """A point's value on one axis: its label, or "any" for an axis that does
    not apply to it (the blocks of a method that has none)."""
    col = axis.get("column") or axis["key"]
    ignored = str(df.at[idx, "ignored"]).split(",") if "ignored" in df.columns and _present(df.at[idx, "ignored"]) \
        else []
    if axis["key"] in ignored:
        return "any"
    lab = f"{col}_label"
    if lab in df.columns and isinstance(df.at[idx, lab], str):
        return df.at[idx, lab]
    if col not in df.columns:
        return "?"
    v = df.at[idx, col]
    return RD._x(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else str(v)


def point_text(df: pd.DataFrame, idx, axes: list[dict]) -> str:
    return " ".join(f"{a['key']}={axis_text(df, idx, a)}" for a in axes) or str(df.at[idx, "config_name"])


def _unique(df: pd.DataFrame, col: str) -> list:
    if col not in df.columns:
        return []
    return list(dict.fromkeys(v for v in df[col] if _present(v)))


def settings_rows(plan: dict, df: pd.DataFrame, summary: dict) -> list[list[str]]:
    rows = []
    if summary.get("command"):
        rows.append(["command", f"<code>{esc(summary['command'])}</code>"
                     + (f'<div class="sub">in {esc(summary["cwd"])}</div>' if summary.get("cwd") else "")])
    scenes = _unique(df, "scene")
    paths = _unique(df, "scene_path")
    rows.append(["scene", esc(", ".join(map(str, scenes)) or "?")
                 + (f'<div class="sub">{esc(", ".join(map(str, paths)))}</div>' if paths else "")])
    res = list(dict.fromkeys(f"{int(w)}x{int(h)}" for w, h in zip(df.get("width", []), df.get("height", []))
                             if _present(w) and _present(h)))
    rays = S.number(df["rays"].max()) if "rays" in df.columns else None
    rows.append(["resolution", esc(", ".join(res) or "?") + (f" pixels ({fmt_num(rays)} rays at most per trace)"
                                                                if rays else " pixels")])
    rows.append(["model", esc(", ".join(map(str, _unique(df, "model"))) or "?")])
    rows.append(["seed", esc(", ".join(map(str, _unique(df, "seed"))) or "?")])
    fixed = plan.get("fixed") or {}
    if fixed:
        rows.append(["fixed", "<br>".join(f"<code>{esc(k)}</code> = {esc(v)}" for k, v in fixed.items())])
    for a in plan.get("axes") or []:
        vals = a.get("labels") or [RD._x(v) for v in a.get("values") or []]
        rows.append([f"axis <code>{esc(a['key'])}</code>", esc(", ".join(map(str, vals)))])
    run = []
    if summary.get("mode"):
        run.append(esc(summary["mode"]))
    if summary.get("elapsed_seconds") is not None:
        run.append(f"{S.number(summary['elapsed_seconds']):.1f} s")
    if summary.get("ran_this_time") is not None:
        run.append(f"{fmt_num(summary['ran_this_time'])} point(s) and {fmt_num(summary.get('captured_this_time'))} "
                   f"capture(s) this time")
    if summary.get("finished"):
        run.append(f"finished {esc(summary['finished'])}")
    if run:
        rows.append(["last run", " · ".join(run)])
    return rows


def status_box(df: pd.DataFrame) -> str:
    st = df["status"] if "status" in df.columns else pd.Series(dtype=str)
    n, ok, failed, pending = len(df), int((st == "ok").sum()), int((st == "failed").sum()), int((st == "pending").sum())
    parts = []
    if failed:
        parts.append(f'<div class="bad"><b>{failed} of {n} point(s) failed</b> (errors below); '
                     f"{ok} ok.</div>")
    if pending:
        parts.append(f'<div class="pending"><b>{pending} of {n} point(s) not run yet</b>: run the same command '
                     f"again to go on (the points done are kept).</div>")
    if not failed and not pending:
        parts.append(f'<div class="ok"><b>All {n} points ok.</b></div>')
    return "\n".join(parts)


def points_table(df: pd.DataFrame, plan: dict, ys: list[str]) -> str:
    axes = plan.get("axes") or []
    vals = {y: O._values(df, y) for y in ys}
    rows = []
    for n, idx in enumerate(df.index, 1):
        status = str(df.at[idx, "status"])
        cell = {"ok": "ok", "failed": '<b style="color:#c0392b">failed</b>'}.get(status, '<span class="na">not run</span>')
        pid = str(df.at[idx, "point"])
        rows.append([str(n)] + [esc(axis_text(df, idx, a)) for a in axes] + [cell]
                    + [fmt_num(vals[y].at[idx] if vals[y] is not None else None, 2) for y in ys]
                    + [fmt_num(df.at[idx, "seconds"], 2) if "seconds" in df.columns else "",
                       f'<a href="points/{esc(pid)}.json"><code>{esc(pid)}</code></a>'])
    return table(["#"] + [esc(a["key"]) for a in axes] + ["status"] + [esc(y) for y in ys]
                 + ["seconds", "point file"], rows, left=1 + len(axes))


def failed_table(df: pd.DataFrame, plan: dict) -> str:
    if "status" not in df.columns or not (df["status"] == "failed").any():
        return '<p class="sub">No point failed.</p>'
    axes = plan.get("axes") or []
    rows = []
    for idx in df.index[df["status"] == "failed"]:
        pid = str(df.at[idx, "point"])
        err = df.at[idx, "error"] if "error" in df.columns else None
        rows.append([esc(point_text(df, idx, axes)), f"<code>{esc(err if _present(err) else '(no message)')}</code>",
                     fmt_num(df.at[idx, "attempts"]) if "attempts" in df.columns else "",
                     f'<a href="points/{esc(pid)}.json"><code>{esc(pid)}</code></a>'])
    return table(["point", "error", "attempts", "point file"], rows, left=2)


def chart_section(out: Path, plan: dict) -> str:
    parts = []
    for spec, png in chart_pngs(out, plan):
        name = str(spec.get("name") or plan.get("name"))
        title = str(spec.get("title") or name)
        if png is None:
            parts.append(f'<h3>{esc(title)}</h3><p class="na">chart not drawn (charts/{esc(name)}.png is missing)</p>')
            continue
        links = f'<a href="charts/{esc(name)}.png">charts/{esc(name)}.png</a>'
        if (out / "charts" / f"{name}.csv").is_file():
            links += f' · <a href="charts/{esc(name)}.csv">the numbers drawn (CSV)</a>'
        parts.append(f"<h3>{esc(title)}</h3>{img_tag(png, title)}<p class=\"sub\">{links}</p>")
    return "\n".join(parts) or '<p class="na">This sweep has no charts.</p>'


def write_sweep_report(out: str | Path, dest: str | Path | None = None) -> Path:
    """Writes OUT/report.html (or `dest`) from the sweep's output folder,
    atomically. Returns its path."""
    f = load_folder(out)
    out, plan, df, summary = f["out"], f["plan"], f["table"], f["summary"]
    name = str(plan.get("name") or out.name)
    ys = statistics(plan)
    text = RD.reading(name, df, plan.get("charts") or [])
    files = [p for p in ("table.parquet", "table.csv", "plan.json", "sweep.json") if (out / p).is_file()]
    body = [
        f"<h1>What-if: {esc(name)}</h1>",
        f'<p class="sub">{esc(plan.get("description") or "")}</p>' if plan.get("description") else "",
        status_box(df),
        "<h2>Settings</h2>",
        table(["setting", "value"], settings_rows(plan, df, summary), left=2),
        "<h2>Reading</h2>",
        f'<p class="reading">{esc(text)}</p>',
        '<p class="sub">Generated from the table below (analysis/trailsim_analysis/readings.py): it follows the '
        "numbers of this run.</p>",
        "<h2>Charts</h2>",
        chart_section(out, plan),
        "<h2>Points</h2>",
        f'<p class="sub">One row per point, in the sweep\'s order; {esc(", ".join(ys))} as the charts draw them '
        "(n/a: failed or not run).</p>",
        points_table(df, plan, ys),
        "<h2>Failed points</h2>",
        failed_table(df, plan),
        "<h2>Files</h2>",
        "<p>" + " · ".join(f'<a href="{esc(p)}">{esc(p)}</a>' for p in files) + "</p>",
        f'<p class="sub">written {esc(_dt.datetime.now().isoformat(timespec="seconds"))} by trailsim_analysis</p>',
    ]
    doc = (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>What-if: {esc(name)}</title>'
           f"<style>{CSS}{EXTRA_CSS}</style></head><body>\n" + "\n".join(b for b in body if b) + "\n</body></html>\n")
    return atomic_write_text(Path(dest) if dest else out / REPORT_NAME, doc)


def main(argv: list[str] | None = None) -> int:
    import argparse
    import sys

    ap = argparse.ArgumentParser(prog="python -m trailsim_analysis sweep-report",
                                 description="Write a sweep's report.html again from its output folder "
                                             "(plan.json, table.parquet, sweep.json, charts/).")
    ap.add_argument("folder", help="the sweep's output folder")
    ap.add_argument("-o", "--output", help="HTML file (default: FOLDER/report.html)")
    a = ap.parse_args(argv)
    try:
        print(write_sweep_report(a.folder, a.output))
    except SweepFolderError as err:
        print(f"sweep-report: {err}", file=sys.stderr)
        return 2
    return 0
