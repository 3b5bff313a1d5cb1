"""PNG previews of per-pixel heat maps (cycles, nodes, hash lookups per pixel).

The multi-channel OpenEXR heat map is written by trailsim itself; for the
preview this module reads a simpler raw format (analysis/README.md):

* a data file of W*H*C little-endian float32 values, row-major from the top
  row of the image, channels interleaved: the value of channel c at pixel
  (x, y) is element ``(y * W + x) * C + c``;
* a JSON sidecar beside it, named like the data file plus ``.json``
  (``heat.f32`` -> ``heat.f32.json``)::

      {"width": W, "height": H, "channels": ["cycles", "nodes", "hash_lookups"],
       "units": {"cycles": "cycles"}, "data": "heat.f32"}

  ``units`` and ``data`` are optional (``data`` is relative to the sidecar).

``trailsim replay TRACE --heatmap OUT.exr`` writes the OpenEXR file and, beside
it, ``OUT.exr.f32`` with its sidecar ``OUT.exr.f32.json`` in this format (the
sidecar also names the EXR, ``"exr"``, and the model). Either the data file or
the sidecar may be passed to every function here; the EXR itself is not read.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

DEFAULT_UNITS = {"cycles": "cycles per pixel", "nodes": "nodes visited per pixel",
                 "hash_lookups": "hash lookups per pixel"}
SIDECAR_SUFFIX = ".json"
#: ``log="auto"``: a channel gets a log colour scale when its largest positive
#: value is more than this many times its smallest (about 2 orders of magnitude).
LOG_SPAN = 100.0
#: Colour of the pixels a log scale cannot show (zero, negative, NaN).
BAD_COLOUR = "#d0d0d0"


class HeatmapFormatError(ValueError):
    """A raw heat map whose sidecar or size does not fit the format."""


def sidecar_path(path: str | Path) -> tuple[Path, Path]:
    """(data file, sidecar) for either of the two paths."""
    p = Path(path)
    if p.suffix == SIDECAR_SUFFIX:
        side = p
        try:
            meta = json.loads(side.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError) as err:
            raise HeatmapFormatError(f"{side}: cannot read the sidecar: {err}") from err
        data = side.parent / meta["data"] if isinstance(meta, dict) and isinstance(meta.get("data"), str) \
            else side.with_suffix("")
        return data, side
    return p, p.with_name(p.name + SIDECAR_SUFFIX)


def read_raw(path: str | Path, width: int | None = None, height: int | None = None,
             channels: list[str] | None = None) -> tuple[dict[str, np.ndarray], dict]:
    """Reads a raw float32 heat map. `path` is the data file or its sidecar;
    without a sidecar, width, height and channels must be given. Returns
    channel name -> (height, width) array, and the sidecar's contents."""
    data_path, side = sidecar_path(path)
    meta: dict[str, Any] = {}
    if side.is_file():
        try:
            meta = json.loads(side.read_text(encoding="utf-8"))
        except json.JSONDecodeError as err:
            raise HeatmapFormatError(f"{side}: not JSON: {err}") from err
        if not isinstance(meta, dict):
            raise HeatmapFormatError(f"{side}: the sidecar must be a JSON object")
    meta.setdefault("width", width)
    meta.setdefault("height", height)
    meta.setdefault("channels", channels or ["value"])
    w, h, chans = meta["width"], meta["height"], meta["channels"]
    if not isinstance(w, int) or not isinstance(h, int) or w <= 0 or h <= 0:
        raise HeatmapFormatError(f"{side}: width and height must be positive integers (got {w!r}, {h!r})")
    if not isinstance(chans, list) or not chans or not all(isinstance(c, str) for c in chans):
        raise HeatmapFormatError(f"{side}: channels must be a non-empty list of names")
    try:
        raw = np.fromfile(data_path, dtype="<f4")
    except OSError as err:
        raise HeatmapFormatError(f"{data_path}: cannot read the heat map data: {err}") from err
    want = w * h * len(chans)
    if raw.size != want:
        raise HeatmapFormatError(
            f"{data_path}: {raw.size * 4} bytes, but {w}x{h} pixels x {len(chans)} channels of float32 "
            f"need {want * 4}")
    img = raw.reshape(h, w, len(chans))
    return {c: img[:, :, i].astype(np.float64) for i, c in enumerate(chans)}, meta


def write_heatmap_png(values: np.ndarray, out: str | Path, title: str = "heat map", units: str | None = None,
                      cmap: str = "inferno", log: bool = False) -> Path:
    """Writes a (height, width) array as a PNG with a colour bar; row 0 is the
    top of the image. `units` goes into the title and onto the colour bar.
    `log` draws a logarithmic colour scale from the smallest positive value;
    zero, negative and NaN pixels are drawn in BAD_COLOUR (grey)."""
    a = np.asarray(values, dtype=np.float64)
    if a.ndim != 2 or a.size == 0:
        raise ValueError(f"a heat map needs a non-empty 2-D array, got shape {a.shape}")
    finite = a[np.isfinite(a)]
    h, w = a.shape
    scale = max(1.0, 480.0 / max(w, h))
    fig, ax = plt.subplots(figsize=(max(3.0, w * scale / 100 + 1.6), max(2.4, h * scale / 100 + 0.8)))
    norm = None
    cm = (matplotlib.colormaps[cmap] if isinstance(cmap, str) else cmap).with_extremes(bad=BAD_COLOUR)
    if log and finite.size and finite.max() > 0:
        from matplotlib.colors import LogNorm
        pos = finite[finite > 0]
        norm = LogNorm(vmin=pos.min(), vmax=pos.max())
        a = np.where(a > 0, a, np.nan)
    im = ax.imshow(a, cmap=cm, origin="upper", interpolation="nearest", norm=norm)
    ax.set_title(f"{title} ({units})" if units else title, fontsize=10)
    ax.set_xticks([])
    ax.set_yticks([])
    bar = fig.colorbar(im, ax=ax, fraction=0.046, pad=0.04)
    if units or norm is not None:
        bar.set_label((units or "") + (" (log scale; grey: 0)" if norm is not None else ""))
    if finite.size:
        ax.set_xlabel(f"{w}x{h}   min {finite.min():.4g}   mean {finite.mean():.4g}   max {finite.max():.4g}",
                      fontsize=8)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100, bbox_inches="tight")
    plt.close(fig)
    return out


def value_span(values: np.ndarray) -> float | None:
    """Largest over smallest positive finite value (None without positive values)."""
    a = np.asarray(values, dtype=np.float64)
    pos = a[np.isfinite(a) & (a > 0)]
    return float(pos.max() / pos.min()) if pos.size else None


def wants_log(values: np.ndarray, span: float = LOG_SPAN) -> bool:
    """True when the positive values span more than `span` (default: 100x,
    about 2 orders of magnitude), so that a linear scale would show only the
    few largest pixels."""
    v = value_span(values)
    return v is not None and v > span


def _log_for(log: bool | str | dict, name: str, arr: np.ndarray) -> bool:
    if isinstance(log, dict):
        log = log.get(name, False)
    if log == "auto":
        return wants_log(arr)
    if isinstance(log, str):
        raise ValueError(f"log must be True, False, 'auto' or a dict of them per channel, got {log!r}")
    return bool(log)


def preview_channels(path: str | Path, out_dir: str | Path | None = None, log: bool | str | dict = "auto",
                     title: str | None = None, **kw) -> list[dict]:
    """One PNG per channel of a raw heat map, named DATA.CHANNEL.png in
    `out_dir` (default: beside the data). `log`: True, False, "auto" (a log
    scale for the channels whose positive values span more than LOG_SPAN) or
    a dict channel -> one of those. Returns per channel a dict: channel, png,
    log, units, min, mean, max, sum (over the finite pixels), zero (pixels
    equal to 0), pixels."""
    chans, meta = read_raw(path, **kw)
    data_path, _ = sidecar_path(path)
    out_dir = Path(out_dir) if out_dir else data_path.parent
    units = meta.get("units") if isinstance(meta.get("units"), dict) else {}
    title = title or meta.get("title") or data_path.stem
    outs = []
    for name, arr in chans.items():
        use_log = _log_for(log, name, arr)
        unit = units.get(name) or DEFAULT_UNITS.get(name)
        png = write_heatmap_png(arr, out_dir / f"{data_path.name}.{name}.png", title=f"{title}: {name}",
                                units=unit, log=use_log)
        finite = arr[np.isfinite(arr)]
        outs.append({"channel": name, "png": png, "log": use_log, "units": unit,
                     "min": float(finite.min()) if finite.size else None,
                     "mean": float(finite.mean()) if finite.size else None,
                     "max": float(finite.max()) if finite.size else None,
                     "sum": float(finite.sum()) if finite.size else None,
                     "span": value_span(arr), "zero": int((arr == 0).sum()), "pixels": int(arr.size)})
    return outs


def preview_raw(path: str | Path, out_dir: str | Path | None = None, log: bool | str | dict = False,
                **kw) -> list[Path]:
    """One PNG per channel of a raw heat map, named DATA.CHANNEL.png in
    `out_dir` (default: beside the data); `log` as in preview_channels
    (default: linear). Returns the PNG paths."""
    return [c["png"] for c in preview_channels(path, out_dir, log=log, **kw)]


def write_raw(path: str | Path, channels: dict[str, np.ndarray], units: dict[str, str] | None = None,
              **extra) -> tuple[Path, Path]:
    """Writes the raw format (for tests and for tools that make heat maps in
    Python): data at `path`, sidecar at PATH.json."""
    names = list(channels)
    arrs = [np.asarray(channels[n], dtype="<f4") for n in names]
    if not arrs or any(a.shape != arrs[0].shape or a.ndim != 2 for a in arrs):
        raise ValueError("every channel must be a 2-D array of one shape")
    h, w = arrs[0].shape
    p = Path(path)
    np.stack(arrs, axis=-1).astype("<f4").tofile(p)
    meta = {"width": int(w), "height": int(h), "channels": names, **extra}
    if units:
        meta["units"] = units
    side = p.with_name(p.name + SIDECAR_SUFFIX)
    side.write_text(json.dumps(meta, indent=2), encoding="utf-8")
    return p, side
