"""Loading trailsim's JSON statistics and flattening them into rows.

A *dataset* is a folder of JSON files, each the ``--json`` output of one
trailsim command, plus an index (``index.json``, written by the main job) that
says which command made which file. Without an index the kind of each file is
told from its keys, so a folder of hand-collected JSON works too.

The rows this module returns are plain dicts; every key that a command may not
print yet is optional and comes back as ``None`` (charts then say "not
available" instead of failing).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

INDEX_FORMAT = "trailsim-report-index"
INDEX_VERSION = 1

RAY_TYPES = ("primary", "shadow", "diffuse")
#: The hash method's building blocks the main job measures, in trailsim's
#: spelling (sim/golden/stats.cpp blocks_name: fixed order, comma separated).
FULL_BLOCKS = "uncle,grand_uncle,postponed"
BLOCK_ORDER = ("uncle", "grand_uncle", "postponed", "tmask", "resume")
#: Where a backtrack's target came from, stacked bottom to top in the chart.
AVOIDING_MECHANISMS = ("postponed", "uncle", "grand_uncle")
BACKTRACK_BINS = ("0", "1", "2", "3+")
BASELINE = "stack"
#: Methods in the order tables list them.
METHOD_ORDER = {"stack": 0, "restart": 1, "parent": 2, "hash": 3}


def normalize_blocks(blocks: str | None) -> str:
    """trailsim's canonical block list: known names in fixed order, or "none"."""
    if not blocks or blocks == "none":
        return "none"
    if blocks == "all":
        return ",".join(BLOCK_ORDER)
    names = [b.strip() for b in blocks.split(",") if b.strip()]
    known = [b for b in BLOCK_ORDER if b in names]
    unknown = sorted(b for b in names if b not in BLOCK_ORDER)
    return ",".join(known + unknown) or "none"


def config_key(method: str, blocks: str | None = None) -> str:
    """The name trailsim gives a method configuration (MethodConfig::name):
    ``stack``, ``restart``, ``parent``, ``hash[uncle,grand_uncle,postponed]``."""
    if method != "hash":
        return method
    return f"hash[{normalize_blocks(blocks)}]"


def config_label(config: str) -> str:
    """Short label for charts: the full hash configuration is just "hash"."""
    if config == config_key("hash", FULL_BLOCKS):
        return "hash"
    return config


def config_sort_key(config: str) -> tuple:
    order = {"stack": 0, "restart": 1, "parent": 2, config_key("hash", "none"): 3, config_key("hash", FULL_BLOCKS): 4}
    return (order.get(config, 5), config)


def ray_sort_key(ray_type: str) -> tuple:
    return (RAY_TYPES.index(ray_type) if ray_type in RAY_TYPES else len(RAY_TYPES), ray_type)


def get(d: Any, *path: str, default: Any = None) -> Any:
    """d[path[0]][path[1]]..., or `default` where a key is missing."""
    for p in path:
        if not isinstance(d, dict) or p not in d:
            return default
        d = d[p]
    return d


def number(x: Any) -> float | None:
    """A finite float, or None (missing, null, text, NaN)."""
    if isinstance(x, bool) or x is None:
        return None
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def ratio(a: Any, b: Any) -> float | None:
    a, b = number(a), number(b)
    if a is None or b is None or b == 0:
        return None
    return a / b


# ---------------------------------------------------------------------------
# Telling the kind of a JSON file from its keys (for folders without index).

def guess_kind(data: Any) -> str | None:
    """"info", "check", "capture", "trace_info", "replay", "regs", or None."""
    if not isinstance(data, dict):
        return None
    if data.get("format") == INDEX_FORMAT:
        return "index"
    if "regs_file" in data or data.get("format") == "trailsim-regs":
        return "regs"
    if "model" in data and ("cycles" in data or "rays" in data):
        return "replay"
    if "ray_type" in data and ("tolerance" in data or "results" in data or "mismatches" in data):
        return "check"
    if "chunks" in data and "header" in data:
        return "trace_info"
    if "events" in data and "header" in data:
        return "capture"
    if "scene" in data and "bvh" in data:
        return "info"
    return None


def header_meta(header: dict | None) -> dict:
    """Scene, ray type and method configuration from a trace header's JSON."""
    if not isinstance(header, dict):
        return {}
    meta = {}
    for src, dst in (("scene", "scene"), ("ray_type", "ray_type"), ("method", "method")):
        if isinstance(header.get(src), str):
            meta[dst] = header[src]
    blocks = header.get("blocks")
    if isinstance(blocks, bool):
        blocks = None
    if isinstance(blocks, int):  # the trace header keeps the bit mask
        blocks = ",".join(b for i, b in enumerate(BLOCK_ORDER) if blocks >> i & 1) or "none"
    if isinstance(blocks, str):
        meta["blocks"] = normalize_blocks(blocks)
    if "method" in meta:
        meta["config"] = config_key(meta["method"], meta.get("blocks"))
    return meta


def meta_from_data(kind: str, data: dict) -> dict:
    """What an index entry would say, recovered from the file itself."""
    meta: dict = {}
    if kind in ("info", "check"):
        name = get(data, "scene", "name")
        if isinstance(name, str):
            meta["scene"] = name
    if kind == "check":
        meta["ray_type"] = data.get("ray_type")
        if data.get("method") not in (None, "all"):
            meta["method"] = data["method"]
            meta["blocks"] = normalize_blocks(data.get("blocks"))
            meta["config"] = data.get("config") or config_key(meta["method"], meta["blocks"])
    if kind in ("capture", "trace_info"):
        meta.update(header_meta(data.get("header")))
    if kind == "replay":
        meta.update(header_meta(data.get("trace")))
        meta["model"] = data.get("model")
    if kind == "regs" and isinstance(data.get("scene"), str):
        meta["scene"] = data["scene"]
    return {k: v for k, v in meta.items() if v is not None}


# ---------------------------------------------------------------------------

@dataclass
class Entry:
    """One JSON file of a dataset, with what the index says about it."""

    kind: str
    path: Path
    data: Any
    meta: dict = field(default_factory=dict)

    @property
    def scene(self) -> str | None:
        return self.meta.get("scene")

    @property
    def ray_type(self) -> str | None:
        return self.meta.get("ray_type")

    @property
    def config(self) -> str | None:
        c = self.meta.get("config")
        if c is None and self.meta.get("method"):
            c = config_key(self.meta["method"], self.meta.get("blocks"))
        return c


@dataclass
class Dataset:
    """The JSON files of one report, grouped by kind."""

    root: Path
    index: dict
    entries: list[Entry]
    #: Files that could not be read (path, reason): shown in the report.
    unreadable: list[tuple[str, str]] = field(default_factory=list)

    def of_kind(self, kind: str) -> list[Entry]:
        return [e for e in self.entries if e.kind == kind]

    @property
    def failures(self) -> list[dict]:
        return list(self.index.get("failures") or [])

    def scenes(self) -> dict[str, dict]:
        """Scene name -> its info JSON (or the scene/bvh part of a check)."""
        out: dict[str, dict] = {}
        for e in self.of_kind("info"):
            if e.scene:
                out[e.scene] = e.data
        for e in self.of_kind("check"):
            if e.scene and e.scene not in out and isinstance(e.data, dict):
                out[e.scene] = {"scene": e.data.get("scene"), "bvh": e.data.get("bvh")}
        return out

    def regs(self) -> dict | None:
        r = self.of_kind("regs")
        return r[0].data if r else None

    def check_results(self) -> list[dict]:
        """One row per (scene, ray type, configuration) that trailsim check ran,
        including every result of a ``--method all`` file."""
        rows = []
        for e in self.of_kind("check"):
            d = e.data if isinstance(e.data, dict) else {}
            scene = e.scene or get(d, "scene", "name")
            ray = e.ray_type or d.get("ray_type")
            results = d.get("results") if isinstance(d.get("results"), list) else [d]
            for r in results:
                if not isinstance(r, dict):
                    continue
                method = r.get("method") or e.meta.get("method")
                if not method or method == "all":
                    continue
                cfg = r.get("config") or config_key(method, r.get("blocks"))
                stats = r.get("stats") if isinstance(r.get("stats"), dict) else {}
                rows.append({
                    "scene": scene, "ray_type": ray, "config": cfg, "method": method,
                    "blocks": normalize_blocks(r.get("blocks")) if method == "hash" else "none",
                    "rays": number(r.get("rays")),
                    "mismatches": number(r.get("mismatches")),
                    "mismatch_examples": r.get("mismatch_examples") or [],
                    "refused": r.get("refused"),
                    "rays_per_second": number(r.get("rays_per_second")),
                    "seconds": number(r.get("seconds")),
                    "lookups": stats.get("lookups") if isinstance(stats.get("lookups"), dict) else None,
                    "backtracks": stats.get("backtracks") if isinstance(stats.get("backtracks"), dict) else None,
                    "state_bits": stats.get("state_bits_per_ray") if isinstance(stats.get("state_bits_per_ray"), dict) else None,
                    "nodes_visited": number(stats.get("nodes_visited")),
                    "path": str(e.path.relative_to(self.root)) if e.path.is_relative_to(self.root) else str(e.path),
                })
        return rows

    def replay_results(self) -> list[dict]:
        """One row per replay file: scene, ray type, configuration, model, setting."""
        rows = []
        for e in self.of_kind("replay"):
            d = e.data if isinstance(e.data, dict) else {}
            rows.append({
                "scene": e.scene, "ray_type": e.ray_type, "config": e.config,
                "method": e.meta.get("method"), "blocks": e.meta.get("blocks"),
                "model": e.meta.get("model") or d.get("model"),
                "setting": e.meta.get("setting") or "default",
                "rays": number(d.get("rays")),
                "cycles": number(d.get("cycles")),
                "cycles_per_ray": number(d.get("cycles_per_ray")),
                "rays_per_cycle": number(d.get("rays_per_cycle")),
                "sim_seconds": number(d.get("sim_seconds")),
                "sim_cpu_seconds": number(d.get("sim_cpu_seconds")),
                "error_bound": number(d.get("error_bound")),
                "lookups": d.get("lookups") if isinstance(d.get("lookups"), dict) else None,
                "backtracks": d.get("backtracks") if isinstance(d.get("backtracks"), dict) else None,
                "state_bits": d.get("state_bits_per_ray") if isinstance(d.get("state_bits_per_ray"), dict) else None,
                "preset": d.get("preset"),
                "slots": number(_dig(d, "slots", "count")),
                "storage_kib": number(_dig(d, "storage", "total_kib")),
                "area_mm2": number(_dig(d, "area", "total_mm2")),
                "energy_pj_per_ray": number(_dig(d, "energy", "per_ray_pj")),
                "rays_per_second": number(_dig(d, "throughput", "rays_per_second")),
                "clock_mhz": number(_dig(d, "throughput", "clock_mhz")),
                "units": number(_dig(d, "throughput", "units")),
                "path": str(e.path.relative_to(self.root)) if e.path.is_relative_to(self.root) else str(e.path),
            })
        return rows


def _dig(d: Any, *keys: str) -> Any:
    """d[k0][k1]..., or None where a level is missing."""
    for k in keys:
        if not isinstance(d, dict):
            return None
        d = d.get(k)
    return d


def read_json(path: Path) -> Any:
    with open(path, encoding="utf-8") as f:
        return json.load(f)


def load_dataset(root: str | Path, index: str | Path | None = None) -> Dataset:
    """Reads a report folder. `index` defaults to ROOT/index.json; without one
    every *.json under ROOT is read and classified by its keys."""
    root = Path(root)
    index_path = Path(index) if index else root / "index.json"
    entries: list[Entry] = []
    unreadable: list[tuple[str, str]] = []
    idx: dict = {}
    if index_path.is_file():
        idx = read_json(index_path)
        if not isinstance(idx, dict):
            raise ValueError(f"{index_path}: an index must be a JSON object")
        for f in idx.get("files") or []:
            if not isinstance(f, dict) or "path" not in f:
                continue
            p = (index_path.parent / f["path"]) if not Path(f["path"]).is_absolute() else Path(f["path"])
            kind = f.get("kind")
            if kind == "heatmap":
                continue  # raw pixel data, read by heatmap.py
            try:
                data = read_json(p)
            except (OSError, json.JSONDecodeError) as err:
                unreadable.append((f["path"], str(err)))
                continue
            kind = kind or guess_kind(data)
            if kind is None:
                continue
            meta = meta_from_data(kind, data) if isinstance(data, dict) else {}
            meta.update({k: v for k, v in f.items() if k not in ("path", "kind") and v is not None})
            if "blocks" in meta:
                meta["blocks"] = normalize_blocks(meta["blocks"])
            entries.append(Entry(kind, p, data, meta))
    else:
        for p in sorted(root.rglob("*.json")):
            try:
                data = read_json(p)
            except (OSError, json.JSONDecodeError) as err:
                unreadable.append((str(p.relative_to(root)), str(err)))
                continue
            kind = guess_kind(data)
            if kind in (None, "index"):
                continue
            entries.append(Entry(kind, p, data, meta_from_data(kind, data)))
    return Dataset(root, idx, entries, unreadable)


# ---------------------------------------------------------------------------
# Rows the charts and tables are drawn from.

def _prefer(replays: Iterable[dict], model: str = "cycle") -> dict[tuple, dict]:
    """(scene, ray type, config) -> the replay row of `model`, default setting
    first (a preset's replay, another unit, never stands in for it)."""
    out: dict[tuple, dict] = {}
    for r in replays:
        if r["model"] != model or str(r["setting"]).startswith("preset:"):
            continue
        k = (r["scene"], r["ray_type"], r["config"])
        if k not in out or r["setting"] == "default":
            out[k] = r
    return out


def method_rows(ds: Dataset) -> list[dict]:
    """One row per (scene, ray type, configuration), merging the check and the
    cycle model's replay: host rays/s and mismatches from the check; cycles,
    lookups, backtracks and state bits from the cycle replay where there is
    one, else from the check."""
    checks = {(c["scene"], c["ray_type"], c["config"]): c for c in ds.check_results()}
    cycle = _prefer(ds.replay_results(), "cycle")
    keys = sorted(set(checks) | set(cycle),
                  key=lambda k: (str(k[0]), ray_sort_key(str(k[1])), config_sort_key(str(k[2]))))
    rows = []
    for k in keys:
        c, r = checks.get(k, {}), cycle.get(k, {})
        src = r if r else c
        rows.append({
            "scene": k[0], "ray_type": k[1], "config": k[2], "label": config_label(str(k[2])),
            "method": c.get("method") or r.get("method"),
            "rays": r.get("rays") or c.get("rays"),
            "cycles_per_ray": r.get("cycles_per_ray"),
            "host_rays_per_second": c.get("rays_per_second"),
            "mismatches": c.get("mismatches"),
            "refused": c.get("refused"),
            "lookups": src.get("lookups") or c.get("lookups"),
            "backtracks": src.get("backtracks") or c.get("backtracks"),
            "state_bits": src.get("state_bits") or c.get("state_bits"),
            "stats_from": "replay:cycle" if r else ("check" if c else None),
        })
    return rows


def lookups_avoided(lookups: dict | None) -> dict | None:
    """Backtrack targets by mechanism and the share that needed no hash lookup.
    None without a lookups object."""
    if not isinstance(lookups, dict):
        return None
    parts = {m: number(lookups.get(m)) or 0.0 for m in AVOIDING_MECHANISMS}
    hash_ = number(lookups.get("hash")) or 0.0
    total = hash_ + sum(parts.values())
    return {**parts, "hash": hash_, "total": total,
            "avoided_fraction": (sum(parts.values()) / total) if total else None}


def scene_depth(info: dict | None) -> float | None:
    return number(get(info, "bvh", "depth"))


def relative_speed_rows(rows: list[dict], baseline: str = BASELINE) -> list[dict]:
    """Speed of each configuration relative to `baseline` per scene and ray
    type. ``cycles_speedup`` = baseline cycles/ray / config cycles/ray;
    ``host_speedup`` = config host rays/s / baseline host rays/s. Both > 1 mean
    faster than the baseline; None where a number is missing."""
    base = {(r["scene"], r["ray_type"]): r for r in rows if r["config"] == baseline}
    out = []
    for r in rows:
        if r["config"] == baseline:
            continue
        b = base.get((r["scene"], r["ray_type"]), {})
        out.append({
            "scene": r["scene"], "ray_type": r["ray_type"], "config": r["config"], "label": r["label"],
            "cycles_per_ray": r.get("cycles_per_ray"), "baseline_cycles_per_ray": b.get("cycles_per_ray"),
            "cycles_speedup": ratio(b.get("cycles_per_ray"), r.get("cycles_per_ray")),
            "host_rays_per_second": r.get("host_rays_per_second"),
            "baseline_host_rays_per_second": b.get("host_rays_per_second"),
            "host_speedup": ratio(r.get("host_rays_per_second"), b.get("host_rays_per_second")),
        })
    return out


def speed_accuracy_rows(ds: Dataset, reference_model: str = "cycle") -> list[dict]:
    """Rows {scene, ray_type, config, model, setting, rays_per_second,
    rel_error, error_bound} for the speed-against-accuracy chart: rel_error is
    |cycles/ray - reference cycles/ray| / reference cycles/ray on the same
    trace; rays_per_second is simulated rays per host second of the model."""
    # Replays with a preset run another unit, not the same one faster or
    # slower: they are no point of this chart.
    replays = [r for r in ds.replay_results() if not str(r["setting"]).startswith("preset:")]
    ref = _prefer(replays, reference_model)
    rows = []
    for r in replays:
        k = (r["scene"], r["ray_type"], r["config"])
        base = ref.get(k)
        rel = None
        if base is not None and r["cycles_per_ray"] is not None:
            d = ratio(abs(r["cycles_per_ray"] - (base["cycles_per_ray"] or 0.0)), base["cycles_per_ray"])
            rel = d
        rows.append({
            "scene": r["scene"], "ray_type": r["ray_type"], "config": r["config"], "model": r["model"],
            "setting": r["setting"], "rays_per_second": ratio(r["rays"], r["sim_seconds"]),
            "rel_error": rel,
            "error_bound": r["error_bound"],
        })
    return rows


def equal_cost_rows(ds: Dataset) -> list[dict]:
    """One row per (scene, ray type, setting, config) of the cycle model's
    replays: the default unit (every method 32 slots, storage unequal) and
    each preset's (`setting` preset:NAME: equal storage, or a GPU), with
    slots, storage, area, energy, rays/s, and rays/s against the stack of
    the same scene, ray type and setting."""
    reps = [r for r in ds.replay_results() if r["model"] == "cycle"]
    stack = {(r["scene"], r["ray_type"], r["setting"]): r for r in reps if r["method"] == "stack"}
    out = []
    for r in sorted(reps, key=lambda r: (str(r["scene"]), RAY_TYPES.index(r["ray_type"]) if r["ray_type"] in RAY_TYPES
                                         else 9, str(r["setting"]) != "default", str(r["setting"]),
                                         METHOD_ORDER.get(r["method"], 9), str(r["config"]))):
        b = stack.get((r["scene"], r["ray_type"], r["setting"]))
        out.append({**{k: r.get(k) for k in ("scene", "ray_type", "setting", "config", "method", "slots", "storage_kib",
                                             "area_mm2", "energy_pj_per_ray", "rays_per_second", "cycles_per_ray",
                                             "clock_mhz", "units", "path")},
                    "vs_stack": ratio(r.get("rays_per_second"), b.get("rays_per_second")) if b else None})
    return out
