"""The HTML report: one self-contained file (charts embedded as base64 PNG,
tables as HTML, no external assets) from a folder of trailsim JSON files and
its index.

Order, so that it reads at a glance: status (mismatches, failed steps), the
headline numbers (scene, triangles, depth, hash |D|/|T|, cycles per ray per
method, lookups avoided, state bits), the charts, the tables behind them, and
last every raw JSON file, linked and embedded.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
from pathlib import Path
from typing import Any

from trailsim_analysis import charts as C
from trailsim_analysis import heatmap as H
from trailsim_analysis import stats as S
from trailsim_analysis.files import atomic_write_text, read_json
from trailsim_analysis.htmlparts import CSS, esc, fmt_num, fmt_pct, fmt_ratio, img_tag, table  # noqa: F401

# ---------------------------------------------------------------------------

def headline(ds: S.Dataset, rows: list[dict]) -> str:
    """Scene cards, then cycles per ray, lookups avoided and state bits."""
    out = []
    scenes = ds.scenes()
    for name in sorted(scenes) or ["?"]:
        info = scenes.get(name, {})
        hash_ = S.get(info, "hash") or {}
        cards = [
            ("scene", esc(name) + (f'<div class="k">{esc(S.get(info, "scene", "source"))}</div>'
                                   if S.get(info, "scene", "source") else "")),
            ("triangles", fmt_num(S.get(info, "scene", "triangles"))),
            ("BVH depth", fmt_num(S.get(info, "bvh", "depth"))),
            ("BVH nodes", fmt_num(S.get(info, "bvh", "nodes"))
             + f'<div class="k">{fmt_num(S.get(info, "bvh", "inner_nodes"))} inner, '
               f'{fmt_num(S.get(info, "bvh", "leaves"))} leaves</div>'),
            ("hash |D|/|T|", (f"{S.number(hash_.get('d_over_t')):.3f}" if S.number(hash_.get("d_over_t")) is not None
                              else '<span class="na">n/a</span>')
             + f'<div class="k">{esc(hash_.get("scheme", ""))} {fmt_num(hash_.get("keys"))} keys, '
               f'{fmt_num(hash_.get("bits_per_key"))} bits/key</div>'),
        ]
        out.append('<div class="cards">' + "".join(
            f'<div class="card"><div class="k">{esc(k)}</div><div class="v">{v}</div></div>' for k, v in cards)
            + "</div>")
        srows = [r for r in rows if r["scene"] == name]
        configs = sorted({r["config"] for r in srows}, key=S.config_sort_key)
        rays = sorted({r["ray_type"] for r in srows}, key=lambda t: S.ray_sort_key(str(t)))

        def cell(ray, cfg, key):
            r = next((x for x in srows if x["ray_type"] == ray and x["config"] == cfg), None)
            return r.get(key) if r else None

        out.append("<h3>Cycles per ray (cycle model)</h3>")
        out.append(table(["ray type", "rays"] + [esc(S.config_label(c)) for c in configs],
                         ([esc(t), fmt_num(max((S.number(cell(t, c, "rays")) or 0 for c in configs), default=None))]
                          + [fmt_num(cell(t, c, "cycles_per_ray")) for c in configs] for t in rays)))

        out.append("<h3>Hash lookups avoided</h3>")
        full, none_ = S.config_key("hash", S.FULL_BLOCKS), S.config_key("hash", "none")
        lrows = []
        for t in rays:
            av = S.lookups_avoided(cell(t, full, "lookups"))
            base = S.lookups_avoided(cell(t, none_, "lookups"))
            nrays = S.number(cell(t, full, "rays"))
            per = (lambda v: fmt_num(S.ratio(v, nrays), 2)) if nrays else (lambda v: '<span class="na">n/a</span>')
            if av is None:
                lrows.append([esc(t)] + ['<span class="na">n/a</span>'] * 6)
                continue
            lrows.append([esc(t), f"<b>{fmt_pct(av['avoided_fraction'])}</b>", per(av["postponed"]),
                          per(av["uncle"]), per(av["grand_uncle"]), per(av["hash"]),
                          per(base["hash"]) if base else '<span class="na">n/a</span>'])
        out.append(table(["ray type", "avoided", "postponed / ray", "uncle / ray", "grand uncle / ray",
                          "hash lookups left / ray", "hash lookups / ray without blocks"], lrows))

        out.append("<h3>State per ray (bits)</h3>")
        brows = []
        for c in configs:
            best = None
            for t in rays:
                sb = cell(t, c, "state_bits")
                if isinstance(sb, dict) and S.number(sb.get("total")) is not None:
                    if best is None or S.number(sb["total"]) > S.number(best["total"]):
                        best = sb
            if best is None:
                brows.append([esc(S.config_label(c)), '<span class="na">n/a</span>', ""])
            else:
                parts = " + ".join(f"{esc(k)} {fmt_num(v)}" for k, v in best.items()
                                   if k not in ("total", "stack_onchip"))
                if "stack_onchip" in best:
                    parts += f" (of the stack, {fmt_num(best['stack_onchip'])} on chip)"
                brows.append([esc(S.config_label(c)), f"<b>{fmt_num(best['total'])}</b>", parts])
        out.append(table(["method", "bits", "registers"], brows) +
                   '<p class="sub">The largest over the ray types (the stack uses a different depth per ray type); '
                   f'tree depth {fmt_num(S.get(info, "bvh", "depth"))}.</p>')
    return "\n".join(out)


def status_box(ds: S.Dataset, checks: list[dict]) -> str:
    mism = [c for c in checks if (S.number(c.get("mismatches")) or 0) > 0]
    refused = [c for c in checks if c.get("refused")]
    failures = ds.failures
    parts = []
    if not checks:
        parts.append('<div class="bad">No check against Embree in this folder.</div>')
    elif mism:
        total = sum(S.number(c["mismatches"]) or 0 for c in mism)
        items = "".join(
            f"<li>{esc(c['scene'])} / {esc(c['ray_type'])} / {esc(c['config'])}: {fmt_num(c['mismatches'])} of "
            f"{fmt_num(c['rays'])} rays" + "".join(f"<br><code>{esc(x)}</code>" for x in c['mismatch_examples'][:5])
            + "</li>" for c in mism)
        parts.append(f'<div class="bad"><b>{fmt_num(total)} mismatches against Embree</b><ul>{items}</ul></div>')
    else:
        n = sum(S.number(c.get("rays")) or 0 for c in checks)
        parts.append(f'<div class="ok"><b>Every result matches Embree</b>: {len(checks)} checks, '
                     f'{fmt_num(n)} rays.</div>')
    if refused:
        parts.append('<div class="bad">Refused: ' + "; ".join(
            f"{esc(c['scene'])}/{esc(c['ray_type'])}/{esc(c['config'])}: {esc(c['refused'])}" for c in refused)
            + "</div>")
    if failures:
        items = "".join(f"<li><b>{esc(f.get('step'))}</b> (exit {esc(f.get('rc'))}): "
                        f"<code>{esc(f.get('command'))}</code><pre>{esc(f.get('message', ''))}</pre></li>"
                        for f in failures)
        parts.append(f'<div class="bad"><b>{len(failures)} step(s) failed</b><ul>{items}</ul></div>')
    if ds.unreadable:
        parts.append('<div class="bad">Unreadable files: ' + "; ".join(
            f"{esc(p)}: {esc(e)}" for p, e in ds.unreadable) + "</div>")
    return "\n".join(parts)


def relative_speed_table(rel: list[dict]) -> str:
    return table(["scene", "ray type", "method", "cycles/ray", "stack cycles/ray", "speed vs stack (cycles)",
                  "host rays/s", "stack host rays/s", "speed vs stack (host)"],
                 ([esc(r["scene"]), esc(r["ray_type"]), esc(r["label"]), fmt_num(r["cycles_per_ray"]),
                   fmt_num(r["baseline_cycles_per_ray"]), fmt_ratio(r["cycles_speedup"]),
                   fmt_num(r["host_rays_per_second"]), fmt_num(r["baseline_host_rays_per_second"]),
                   fmt_ratio(r["host_speedup"])] for r in rel), left=3)


def speed_accuracy_table(rows: list[dict]) -> str:
    pts = C.speed_accuracy_points(rows)
    return table(["scene", "ray type", "model", "setting", "runs", "mean error in cycles/ray", "largest error",
                  "claimed error bound", "median simulated rays/s"],
                 ([esc(p["scene"] + (f" ({p['trace']})" if p["trace"] else "")), esc(p["ray_type"]), esc(p["model"]),
                   esc(p["setting"]), fmt_num(p["n"]),
                   fmt_pct(p["rel_error"]), fmt_pct(p["max_rel_error"]), fmt_pct(p["error_bound"]),
                   fmt_num(p["rays_per_second"])] for p in pts), left=4)


def checks_table(checks: list[dict]) -> str:
    return table(["scene", "ray type", "method", "rays", "mismatches", "host rays/s", "nodes/ray", "file"],
                 ([esc(c["scene"]), esc(c["ray_type"]), esc(c["config"]), fmt_num(c["rays"]),
                   (f'<b style="color:#c0392b">{fmt_num(c["mismatches"])}</b>' if (S.number(c["mismatches"]) or 0)
                    else fmt_num(c["mismatches"])) if not c.get("refused") else f"refused: {esc(c['refused'])}",
                   fmt_num(c["rays_per_second"]), fmt_num(S.ratio(c["nodes_visited"], c["rays"]), 2),
                   f'<a href="{esc(c["path"])}">{esc(c["path"])}</a>'] for c in checks), left=3)


#: What each channel of trailsim's heat map holds, per pixel (summed over the
#: pixel's rays), and the replay statistic that the sum over all pixels equals.
HEATMAP_CHANNELS = {
    "cycles": ("cycles from the ray's load into a unit slot to its retire (its latency, with the other rays in "
               "flight competing for the units and memory), summed over the pixel's rays; in the functional model "
               "the ray's operations in series instead",
               "ray_latency.mean × rays"),
    "nodes": ("BVH nodes the ray visited (inner nodes whose boxes were tested, and leaves), summed over the pixel's "
              "rays", "traversal.node_visits"),
    "hash_lookups": ("backtracks that needed a hash lookup (a D read, then a T read): those that the postponed-node "
                     "register and the uncle and grand-uncle links did not avoid, summed over the pixel's rays",
                     "lookups.hash"),
}


def _replay_total(replay: Any, channel: str) -> float | None:
    if not isinstance(replay, dict):
        return None
    if channel == "cycles":
        mean, rays = S.number(S.get(replay, "ray_latency", "mean")), S.number(replay.get("rays"))
        return mean * rays if mean is not None and rays is not None else None
    if channel == "nodes":
        return S.number(S.get(replay, "traversal", "node_visits"))
    if channel == "hash_lookups":
        return S.number(S.get(replay, "lookups", "hash"))
    return None


def _link(root: Path, rel: Any, text: str | None = None) -> str:
    if not rel:
        return '<span class="na">n/a</span>'
    label = esc(text or Path(str(rel)).name)
    if not (root / str(rel)).is_file():
        return f'{label} <span class="na">(missing)</span>'
    return f'<a href="{esc(rel)}">{label}</a>'


def heatmap_section(ds: S.Dataset, charts_dir: Path) -> str:
    """Per heat map of the index (kind "heatmap", path: the raw data's JSON
    sidecar or the data file), one preview per channel with its colour bar
    (log scale where the values span more than heatmap.LOG_SPAN), links to
    the EXR, the raw data and the replay it came from, and per channel the
    range and the sum over the pixels beside the replay's total."""
    files = [f for f in (ds.index.get("files") or []) if isinstance(f, dict) and f.get("kind") == "heatmap"]
    if not files:
        note = (ds.index.get("settings") or {}).get("heatmaps")
        why = f" ({esc(note)})" if isinstance(note, str) and note and not note.endswith(".exr") else ""
        return f'<p class="na">No heat maps in this run{why}.</p>'
    files.sort(key=lambda f: (S.ray_sort_key(str(f.get("ray_type", ""))), str(f.get("config", "")),
                              str(f.get("model", "")), str(f.get("path", ""))))
    out = [
        "<p>Per-pixel heat maps of one replay per ray type, each pixel summed over the pixel's rays (the main "
        "job traces one primary ray per pixel; shadow and diffuse rays start where it hit, so the pixels whose "
        "primary ray missed the scene have none and hold 0). trailsim writes each as a multi-channel float "
        "OpenEXR file (<b>the data</b>: open it in any EXR viewer or image library) with a raw float32 copy and "
        "a JSON sidecar beside it; the images below are previews drawn from the raw copy, one per channel, each "
        "with its colour bar. The colour scale is linear unless the non-zero values of a channel span more than "
        f"{H.LOG_SPAN:.0f}× (then logarithmic, and pixels of 0 are grey).</p>",
        table(["channel", "what a pixel holds", "sum over the pixels equals"],
              ([f"<code>{esc(k)}</code>", esc(v[0]), f"<code>{esc(v[1])}</code> of the replay"]
               for k, v in HEATMAP_CHANNELS.items())),
    ]
    for f in files:
        p = ds.root / f["path"]
        ray = f.get("ray_type") or "?"
        model = f.get("model") or "?"
        config = f.get("config")
        label = f"{ray} rays, {S.config_label(config) if config else '?'}, {model} model"
        out.append(f"<h3>{esc(label)}</h3>")
        try:
            data_path, side = H.sidecar_path(p)
            meta = S.read_json(side)
        except (OSError, ValueError, H.HeatmapFormatError):
            data_path, meta = None, {}
        meta = meta if isinstance(meta, dict) else {}
        exr = f.get("exr") or (os.path.relpath(p.parent / meta["exr"], ds.root)
                               if isinstance(meta.get("exr"), str) else None)
        data_rel = f.get("data") or (os.path.relpath(data_path, ds.root) if data_path else None)
        links = [f"EXR: {_link(ds.root, exr)}", f"raw: {_link(ds.root, data_rel)}",
                 f"sidecar: {_link(ds.root, f['path'])}"]
        replay = None
        if f.get("replay"):
            links.append(f"replay: {_link(ds.root, f['replay'])}")
            try:
                replay = S.read_json(ds.root / f["replay"])
            except (OSError, ValueError):
                replay = None
        if meta.get("width") and meta.get("height"):
            links.append(f"{esc(meta['width'])}×{esc(meta['height'])} pixels")
        out.append(f'<p>{" · ".join(links)}</p>')
        try:
            chans = H.preview_channels(p, charts_dir / "heatmaps", log="auto", title=label)
        except (H.HeatmapFormatError, OSError, KeyError, ValueError) as err:
            out.append(f'<p class="na">{esc(f["path"])}: {esc(err)}</p>')
            continue
        rows = []
        for c in chans:
            total = _replay_total(replay, c["channel"])
            agree = ""
            if total is not None and c["sum"] is not None:
                agree = " ✓" if abs(total - c["sum"]) <= 1e-6 * max(1.0, abs(total)) + 0.5 else " ✗"
            rows.append([f"<code>{esc(c['channel'])}</code>", esc(c["units"] or ""),
                         "log" if c["log"] else "linear", fmt_num(c["min"], 2), fmt_num(c["mean"], 2),
                         fmt_num(c["max"], 2), fmt_num(c["sum"]), fmt_num(total) + agree if total is not None
                         else '<span class="na">n/a</span>'])
        out.append(table(["channel", "unit", "scale", "min", "mean", "max", "sum over pixels",
                          "replay total (✓ equal)"], rows, left=3))
        figs = []
        for c in chans:
            name, scale = c["channel"], "log" if c["log"] else "linear"
            png = c["png"]
            link = (f' · <a href="{esc(png.relative_to(ds.root).as_posix())}">{esc(png.name)}</a>'
                    if png.is_relative_to(ds.root) else "")
            figs.append(f"<figure>{img_tag(png, label + ': ' + name)}<figcaption><code>{esc(name)}</code> "
                        f"({scale} scale){link}</figcaption></figure>")
        out.append('<div class="hm">' + "".join(figs) + "</div>")
    return "\n".join(out)


def raw_section(ds: S.Dataset, index_path: Path | None) -> str:
    out = []
    ents = sorted(ds.entries, key=lambda e: str(e.path))
    if index_path is not None and index_path.is_file():
        ents = [S.Entry("index", index_path, S.read_json(index_path))] + ents
    for e in ents:
        rel = e.path.relative_to(ds.root) if e.path.is_relative_to(ds.root) else e.path
        text = json.dumps(e.data, indent=2)
        out.append(f'<details><summary><a href="{esc(rel)}">{esc(rel)}</a> ({esc(e.kind)}, '
                   f'{len(text):,} characters)</summary><pre>{esc(text)}</pre></details>')
    return "\n".join(out) or '<p class="na">No JSON files.</p>'


def equal_cost_section(rows: list[dict]) -> str:
    """The methods at the default unit (32 slots each, so unequal storage)
    and at each preset's (replay --preset: equal storage, or a GPU's
    occupancy), per scene and ray type."""
    if not rows:
        return '<p class="na">No cycle-model replays with storage figures.</p>'
    body = []
    for r in rows:
        setting = r["setting"]
        body.append([esc(r["scene"]), esc(r["ray_type"]),
                     esc("default unit (unit.ray_slots)" if setting == "default" else setting.replace("preset:", "preset ")),
                     esc(r["config"]), fmt_num(r.get("slots"), 0), fmt_num(r.get("storage_kib"), 1),
                     fmt_num(r.get("area_mm2"), 3), fmt_num(r.get("cycles_per_ray"), 2),
                     fmt_num(None if r.get("rays_per_second") is None else r["rays_per_second"] / 1e6, 1),
                     fmt_ratio(r.get("vs_stack")), fmt_num(r.get("energy_pj_per_ray"), 0)])
    return (
        '<p class="sub">The default unit gives every method unit.ray_slots slots, so their on-chip storage differs; '
        "a preset gives every method the same budget of ray state (unit) or a GPU's register file over the kernel's "
        "registers (gpu-titanx): trailsim config --presets says where each value comes from. Rays/s at the "
        "preset's clock and unit count; area at 45 nm and energy per ray are estimates for comparing designs, not "
        "sign-off figures (README, \"Equal cost\").</p>"
        + table(["scene", "ray type", "unit", "method", "slots", "storage KiB", "area mm²", "cycles/ray", "M rays/s",
                 "rays/s vs stack", "energy pJ/ray"], body, left=4))


def whatifs_section(report_dir: Path, whatifs: str | Path) -> str:
    """A link to the what-if report (whatifs.py) in folder `whatifs` (or the
    HTML file itself), with each what-if's reading; a note when there is
    none there."""

    w = Path(whatifs)
    html_file = w if w.suffix == ".html" else w / "whatifs.html"
    if not html_file.is_file():
        return (f'<p class="na">No what-if report in {esc(w)} (run <code>./scripts/whatifs.sh --out {esc(w)}</code> '
                "to make one).</p>")
    try:
        href = os.path.relpath(html_file, report_dir).replace(os.sep, "/")
    except ValueError:
        href = html_file.resolve().as_uri()
    summary = read_json(html_file.with_name("whatifs.json"))
    summary = summary if isinstance(summary, dict) else {}
    st = summary.get("settings") or {}
    where = ", ".join(f"{k} {esc(st[k])}" for k in ("scene", "resolution") if st.get(k))
    out = [f'<p>The ready-made what-ifs{" (" + where + ")" if where else ""}, each chart with its reading: '
           f'<a href="{esc(href)}">{esc(html_file)}</a></p>']
    items = []
    for e in summary.get("whatifs") or []:
        if not isinstance(e, dict) or not e.get("name"):
            continue
        items.append(f'<li><a href="{esc(href)}#{esc(e["name"])}"><b>{esc(e["name"])}</b></a>'
                     + (f' ({esc(e.get("status"))})' if e.get("status") and e.get("status") != "ok" else "")
                     + f': {esc(e.get("reading") or "no results")}</li>')
    if items:
        out.append("<ul>" + "".join(items) + "</ul>")
    return "\n".join(out)


def write_report(folder: str | Path, index: str | Path | None = None, out: str | Path | None = None,
                 title: str = "trailsim report", whatifs: str | Path | None = None) -> Path:
    """Draws the charts into FOLDER/charts/ and writes FOLDER/report.html (or
    `out`). `whatifs`: a folder of the what-ifs command (whatifs.py), linked
    from the report with their readings (default: the index's
    ``settings.whatifs``, if any; none: no such section). Returns the
    report's path."""
    folder = Path(folder)
    ds = S.load_dataset(folder, index)
    index_path = Path(index) if index else folder / "index.json"
    charts_dir = folder / "charts"
    rows = S.method_rows(ds)
    checks = ds.check_results()
    rel = S.relative_speed_rows(rows)
    sa = S.speed_accuracy_rows(ds)
    pngs = C.draw_all(ds, charts_dir)

    settings = ds.index.get("settings") or {}
    if whatifs is None and settings.get("whatifs"):
        whatifs = settings["whatifs"]
    out = Path(out) if out else folder / "report.html"
    sub = []
    if ds.index.get("created"):
        sub.append(f"made {esc(ds.index['created'])}")
    if ds.index.get("trailsim_version"):
        sub.append(esc(ds.index["trailsim_version"]))
    if settings.get("width") and settings.get("height"):
        sub.append(f"{esc(settings['width'])}x{esc(settings['height'])} pixels")
    if settings.get("models"):
        sub.append("models: " + esc(", ".join(settings["models"])))
    if ds.index.get("elapsed_seconds") is not None:
        sub.append(f"{S.number(ds.index['elapsed_seconds']):.0f} s")
    if settings.get("jobs"):
        sub.append(f"{esc(settings['jobs'])} parallel jobs (host rays/s measured under that load)")

    chart_titles = [
        ("cycles_per_ray", "Cycles per ray"),
        ("lookups", "Hash lookups avoided by mechanism"),
        ("backtracks", "Backtrack distances"),
        ("state_bits", "State bits per ray"),
        ("relative_speed", "Relative speed against the stack"),
        ("speed_accuracy", "Speed against accuracy of the models"),
    ]
    body = [
        f"<h1>{esc(title)}</h1>",
        f'<p class="sub">{" · ".join(sub)}</p>' if sub else "",
        status_box(ds, checks),
        "<h2>Headline</h2>",
        headline(ds, rows),
        "<h2>Charts</h2>",
        *(f"<h3>{esc(t)}</h3>{img_tag(pngs[k], t)}" for k, t in chart_titles if k in pngs),
        "<h2>Relative speed against the stack</h2>",
        '<p class="sub">cycles: stack cycles/ray ÷ method cycles/ray (cycle model); host: method rays/s ÷ stack '
        "rays/s (trailsim check, host golden model). Above 1× the method is faster.</p>",
        relative_speed_table(rel),
        "<h2>Equal cost</h2>",
        equal_cost_section(S.equal_cost_rows(ds)),
        "<h2>Speed against accuracy</h2>",
        speed_accuracy_table(sa),
        *(["<h2>What-ifs</h2>", whatifs_section(out.parent.resolve(), whatifs)] if whatifs else []),
        "<h2>Checks against Embree</h2>",
        checks_table(checks),
        "<h2>Heat maps</h2>",
        heatmap_section(ds, charts_dir),
        "<h2>Raw JSON</h2>",
        raw_section(ds, index_path),
        f'<p class="sub">written {esc(_dt.datetime.now().isoformat(timespec="seconds"))} by trailsim_analysis</p>',
    ]
    doc = (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>{esc(title)}</title>'
           f"<style>{CSS}</style></head><body>\n" + "\n".join(body) + "\n</body></html>\n")
    return atomic_write_text(out, doc)
