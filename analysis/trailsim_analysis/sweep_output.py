"""The table and the charts of a sweep (see sweep.py).

The table has one row per point of the sweep, in the sweep's order:

* the point: ``point`` (its id, the name of its file in points/), ``status``
  (ok, failed, pending: not run yet), ``error``, ``attempts``, ``scene``
  (``scene_path`` for files), ``ray_type``, ``method``, ``blocks``,
  ``config_name`` (trailsim's name, e.g. ``hash[uncle,grand_uncle,postponed]``),
  ``model``, ``width``, ``height``, ``seed``, ``capture.OPTION`` and
  ``config.PATH`` for each capture option and configuration parameter the sweep
  sets, ``COLUMN_label`` for an axis given with labels, ``ignored`` (axes that
  do not apply to the point: blocks of a method that has none), ``trace``;
* when and where it ran: ``run_id``, ``seconds``, ``started``, ``finished``,
  ``host``;
* every scalar of the replay's JSON, flattened with dots (``cycles_per_ray``,
  ``memory.hash.hit_rate``, ``backtracks.3+``, ``trace.depth``, ...), and the
  replay's whole effective configuration as ``config.PATH``; lists and the
  ``stat_units`` descriptions are left out;
* derived: ``state_bits_onchip`` (below).

Columns that change from run to run of the same point (timing, ids) are in
VOLATILE_COLUMNS; :func:`comparable` drops them.
"""

from __future__ import annotations

import math
import numbers
from pathlib import Path
from typing import Any, Iterable

import numpy as np
import pandas as pd

from trailsim_analysis.files import replace_into
from trailsim_analysis.scenes import scene_stem

#: Columns that differ between two runs of the same sweep (host timing, ids).
VOLATILE_COLUMNS = ("run_id", "seconds", "started", "finished", "host", "sim_seconds", "sim_cpu_seconds",
                    "node_visits_per_second")
#: Replay keys that are not statistics of the point.
SKIP_STATS = ("stat_units", "config")
#: Derived statistics, with their units.
DERIVED_UNITS = {"state_bits_onchip": "bits"}
MARKERS = ("o", "s", "^", "D", "v", "P", "X")


def flatten(d: Any, prefix: str = "", out: dict | None = None) -> dict:
    """{"a": {"b": 1}} -> {"a.b": 1}; lists are left out."""
    out = {} if out is None else out
    if isinstance(d, dict):
        for k, v in d.items():
            flatten(v, f"{prefix}{k}.", out)
    elif isinstance(d, (list, tuple)):
        pass
    else:
        out[prefix[:-1]] = d
    return out


def _labelled_key(col: str) -> str:
    return f"{col}_label"


def state_bits_onchip(stats: dict) -> float | None:
    """Per-ray state the unit holds on chip, in bits: ``state_bits_per_ray.total``,
    where for the stack the entries actually used (``stack``) are replaced by
    the on-chip entries it reserves (``stack_onchip``, stack.onchip_entries x
    entry bits); deeper entries spill to memory. The other methods keep all
    their state on chip (trail, key, node)."""
    sb = stats.get("state_bits_per_ray")
    if not isinstance(sb, dict) or not isinstance(sb.get("total"), (int, float)):
        return None
    total = sb["total"]
    if isinstance(sb.get("stack_onchip"), (int, float)):
        return total - (sb.get("stack") or 0) + sb["stack_onchip"]
    return total


def point_row(p: dict, rec: dict | None, sw) -> dict:
    status = rec.get("status") if isinstance(rec, dict) else None
    row: dict[str, Any] = {"point": p["id"], "status": status if status in ("ok", "failed") else "pending",
                           "error": (rec or {}).get("error"), "attempts": (rec or {}).get("attempts"),
                           "scene": scene_stem(p["scene"]),
                           "scene_path": p["scene"] if p["scene"] != scene_stem(p["scene"]) else None}
    for k in ("ray_type", "method", "blocks", "config_name", "model", "width", "height", "seed"):
        row[k] = p[k]
    for k, v in p["capture"].items():
        row[f"capture.{k}"] = v
    for k, v in p["config"].items():
        row[f"config.{k}"] = v
    for col, label in p["labels"].items():
        row[_labelled_key(col)] = label
    row["ignored"] = ",".join(p.get("ignored") or []) or None
    row["trace"] = p["trace"]
    for k in ("run_id", "seconds", "started", "finished", "host"):
        row[k] = (rec or {}).get(k)
    stats = (rec or {}).get("stats") if row["status"] == "ok" else None
    if isinstance(stats, dict):
        flat = flatten({k: v for k, v in stats.items() if k not in SKIP_STATS})
        flat.pop("trace.file", None)  # where the trace was: differs between output folders
        for k, v in flat.items():
            if k not in row:
                row[k] = v
        row["state_bits_onchip"] = state_bits_onchip(stats)
        for k, v in flatten(stats.get("config") or {}).items():
            row.setdefault(f"config.{k}", v)
    return row


def build_table(points: list[dict], records: dict[str, dict | None], sw) -> pd.DataFrame:
    """One row per point (in the sweep's order), see the module's doc."""
    rows = [point_row(p, records.get(p["id"]), sw) for p in points]
    front = ["point", "status", "error", "attempts", "scene", "scene_path", "ray_type", "method", "blocks",
             "config_name", "model", "width", "height", "seed"]
    swept = []
    for p in points:
        for k in [f"capture.{c}" for c in p["capture"]] + [f"config.{c}" for c in p["config"]]:
            if k not in swept:
                swept.append(k)
    labels = []
    for r in rows:
        for k in r:
            if k.endswith("_label") and k not in labels:
                labels.append(k)
    meta = ["ignored", "trace", "run_id", "seconds", "started", "finished", "host"]
    fixed = set(front + swept + labels + meta)
    stats, rest = [], []
    seen = set()
    for r in rows:
        for k in r:
            if k in fixed or k in seen:
                continue
            seen.add(k)
            (rest if k.startswith("config.") else stats).append(k)
    cols = front + swept + labels + meta + stats + rest
    df = pd.DataFrame(rows, columns=cols)
    return _arrow_friendly(df)


def _arrow_friendly(df: pd.DataFrame) -> pd.DataFrame:
    """Columns of mixed types (a number in one row, a string in another)
    become strings, so that Parquet can hold them."""
    for c in df.columns:
        if df[c].dtype != object:
            continue
        kinds = {type(v) for v in df[c] if v is not None and not (isinstance(v, float) and math.isnan(v))}
        if len(kinds) > 1 and not kinds <= {int, float}:
            df[c] = [None if v is None or (isinstance(v, float) and math.isnan(v)) else str(v) for v in df[c]]
    return df


def write_table(df: pd.DataFrame, out: Path) -> list[Path]:
    """OUT/table.parquet (pyarrow) and OUT/table.csv, each replaced atomically."""
    pq = replace_into(Path(out) / "table.parquet", lambda t: df.to_parquet(t, engine="pyarrow", index=False))
    csv = replace_into(Path(out) / "table.csv", lambda t: df.to_csv(t, index=False))
    return [pq, csv]


def read_table(out: Path, kind: str = "parquet") -> pd.DataFrame:
    out = Path(out)
    return pd.read_parquet(out / "table.parquet") if kind == "parquet" else pd.read_csv(out / "table.csv")


def comparable(df: pd.DataFrame) -> pd.DataFrame:
    """The table without the columns that change from run to run, rows sorted
    by point id: two runs of the same sweep give equal frames."""
    keep = [c for c in df.columns if c not in VOLATILE_COLUMNS]
    return df[keep].sort_values("point").reset_index(drop=True)


def stat_units(records: Iterable[dict | None]) -> dict[str, str]:
    """Statistic -> unit, from the replays' ``stat_units``."""
    units: dict[str, str] = dict(DERIVED_UNITS)

    def walk(d: dict, prefix: str) -> None:
        for k, v in d.items():
            if isinstance(v, dict) and isinstance(v.get("unit"), str):
                units.setdefault(prefix + k, v["unit"])
            elif isinstance(v, dict):
                walk(v, f"{prefix}{k}.")

    for r in records:
        su = ((r or {}).get("stats") or {}).get("stat_units") if isinstance(r, dict) else None
        if isinstance(su, dict):
            walk(su, "")
    return units


# ---------------------------------------------------------------------------
# Charts

def _column(df: pd.DataFrame, name: str, prefer_config: bool = False) -> str | None:
    """The column a chart names: a statistic, else the configuration parameter
    config.NAME. For x, series and panels (prefer_config) the parameter comes
    first: a replay may report a statistic of the same name (the stack method
    reports stack.onchip_entries too, other methods do not)."""
    order = (f"config.{name}", name) if prefer_config else (name, f"config.{name}")
    for c in order:
        if c in df.columns:
            return c
    return None


def _values(df: pd.DataFrame, expr: str) -> pd.Series | None:
    """A column, or ``A / B`` of two columns."""
    if " / " in expr:
        a, b = (s.strip() for s in expr.split(" / ", 1))
        ca, cb = _column(df, a), _column(df, b)
        if not ca or not cb:
            return None
        return pd.to_numeric(df[ca], errors="coerce") / pd.to_numeric(df[cb], errors="coerce").replace(0, float("nan"))
    c = _column(df, expr)
    return pd.to_numeric(df[c], errors="coerce") if c else None


def _as_list(v: Any) -> list:
    if v is None:
        return []
    return list(v) if isinstance(v, (list, tuple)) else [v]


def _key_of(col: str) -> str:
    return col[len("config."):] if col.startswith("config.") else col


def _is_number(v: Any) -> bool:
    return (isinstance(v, numbers.Real) and not isinstance(v, (bool, np.bool_))
            and not (isinstance(v, float) and math.isnan(v)))


def _text(df: pd.DataFrame, col: str, idx) -> str:
    lab = _labelled_key(col)
    if lab in df.columns and isinstance(df.at[idx, lab], str):
        return df.at[idx, lab]
    v = df.at[idx, col]
    if _is_number(v) and col not in ("width", "height"):
        v = int(v) if float(v).is_integer() else v
        return f"{_key_of(col)}={v}"
    return str(v)


def chart_data(df: pd.DataFrame, spec: dict) -> tuple[pd.DataFrame, dict]:
    """The tidy numbers a chart draws: one row per (panel, series, x, y
    statistic) with the value; and what the chart needs to know about them."""
    ok = df[df["status"] == "ok"]
    xcol = _column(df, str(spec["x"]), prefer_config=True)
    scols = [c for c in (_column(df, str(s), prefer_config=True) for s in _as_list(spec.get("series"))) if c]
    pcol = _column(df, str(spec["panels"]), prefer_config=True) if spec.get("panels") else None
    ys = [str(y) for y in _as_list(spec["y"])]
    info = {"x": xcol, "series": scols, "panels": pcol, "ys": ys, "missing": []}
    if xcol is None:
        info["missing"].append(f"x column {spec['x']!r}")
    rows = []
    if xcol is not None:
        xkey = _key_of(xcol)
        lab = _labelled_key(xcol)
        for y in ys:
            vals = _values(ok, y)
            if vals is None:
                info["missing"].append(f"y {y!r}")
                continue
            for idx in ok.index:
                ignored = str(ok.at[idx, "ignored"] or "").split(",") if "ignored" in ok.columns else []
                xv = ok.at[idx, xcol]
                rows.append({"panel": _text(ok, pcol, idx) if pcol else "",
                             "series": ", ".join(_text(ok, c, idx) for c in scols) or str(y),
                             "x": xv, "x_label": ok.at[idx, lab] if lab in ok.columns else None,
                             "all_x": xkey in ignored, "y_name": y, "y": vals.at[idx]})
    return pd.DataFrame(rows, columns=["panel", "series", "x", "x_label", "all_x", "y_name", "y"]), info


def draw_chart(df: pd.DataFrame, spec: dict, sw, out_dir: Path, units: dict[str, str]):
    """Draws one chart of the sweep: a line per series (y against x), one
    column of panels per value of ``panels``, one row per y statistic. A
    series that does not depend on x (a method the x axis does not apply to)
    is drawn as a dashed horizontal line. Returns (PNG path, the numbers
    drawn as a pivot table); writes NAME.csv (tidy) beside the PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    from trailsim_analysis.charts import _color, not_available

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    name = str(spec.get("name") or sw.name)
    data, info = chart_data(df, spec)
    panels = list(dict.fromkeys(data["panel"])) or [""]
    ys = info["ys"]
    series_order = list(dict.fromkeys(data["series"]))
    colors = {s: _color(i) for i, s in enumerate(series_order)}
    categorical = not all(_is_number(v) for v in data["x"]) if len(data) else False
    if categorical:
        xorder = list(dict.fromkeys(v for v, a in zip(data["x"], data["all_x"]) if not a))
        xorder += [v for v in dict.fromkeys(data["x"]) if v not in xorder]
        xlabels = {}
        for v, lab in zip(data["x"], data["x_label"]):
            if isinstance(lab, str):
                xlabels.setdefault(v, lab)
        xpos = {v: i for i, v in enumerate(xorder)}
    fig, axes = plt.subplots(len(ys), len(panels), figsize=(5.6 * len(panels), 3.8 * len(ys)), squeeze=False,
                             sharex="col")
    for j, pv in enumerate(panels):
        for i, y in enumerate(ys):
            ax = axes[i][j]
            sub = data[(data["panel"] == pv) & (data["y_name"] == y)]
            if sub.empty or sub["y"].isna().all():
                not_available(ax, y if not info["missing"] else ", ".join(info["missing"]))
                continue
            xs_all = sorted(set(sub["x"]), key=(lambda v: xpos[v]) if categorical else float)
            for s in series_order:
                g = sub[sub["series"] == s].dropna(subset=["y"])
                if g.empty:
                    continue
                if g["all_x"].all():
                    ax.axhline(float(g["y"].mean()), ls="--", lw=1.4, color=colors[s],
                               label=f"{s} (any {_key_of(info['x'])})")
                    continue
                g = g.groupby("x", sort=False)["y"].mean()
                xs = sorted(g.index, key=(lambda v: xpos[v]) if categorical else float)
                px = [xpos[v] for v in xs] if categorical else xs
                # Markers differ per series, so that series lying on each other still show.
                ax.plot(px, [g[v] for v in xs], marker=MARKERS[series_order.index(s) % len(MARKERS)], lw=1.6,
                        ms=5, mfc="none" if series_order.index(s) % 2 else None, color=colors[s], label=s)
            if categorical:
                present = set(sub["x"])
                ticks = [v for v in xorder if v in present]
                ax.set_xticks([xpos[v] for v in ticks])
                ax.set_xticklabels([xlabels.get(v, str(v)) for v in ticks], rotation=20 if len(ticks) > 4 else 0)
            else:
                logx = spec.get("logx")
                if logx:
                    base = 2 if logx == 2 or (logx is True and all(float(v) > 0 and math.log2(float(v)).is_integer()
                                                                    for v in xs_all)) else 10
                    ax.set_xscale("log", base=base)
                    ax.xaxis.set_major_formatter(matplotlib.ticker.ScalarFormatter())
                    ax.xaxis.set_minor_locator(matplotlib.ticker.NullLocator())
                ax.set_xticks([float(v) for v in xs_all])
                ax.set_xticklabels([f"{v:g}" for v in (float(v) for v in xs_all)])
            if spec.get("logy"):
                ax.set_yscale("log")
            ax.grid(True, alpha=0.3)
            unit = units.get(y)
            ylab = _as_list(spec.get("ylabel"))
            ax.set_ylabel(ylab[i] if i < len(ylab) else (f"{y} ({unit})" if unit else y))
            if i == len(ys) - 1:
                ax.set_xlabel(str(spec.get("xlabel") or info["x"] and _key_of(info["x"]) or spec["x"]))
            if i == 0 and pv:
                ax.set_title(pv)
            if i == 0 and j == len(panels) - 1 and ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=8, loc="best")
    fig.suptitle(str(spec.get("title") or f"{sw.name}: {', '.join(ys)} by {spec['x']}"), fontsize=12)
    fig.tight_layout()
    png = out_dir / f"{name}.png"
    replace_into(png, lambda t: fig.savefig(t, format="png", dpi=110, bbox_inches="tight"))
    plt.close(fig)
    replace_into(out_dir / f"{name}.csv", lambda t: data.to_csv(t, index=False))
    if data.empty:
        return png, None
    pivot = data.pivot_table(index=["panel", "x"] if len(panels) > 1 else ["x"], columns=["y_name", "series"],
                             values="y", aggfunc="mean", sort=False)
    return png, pivot
