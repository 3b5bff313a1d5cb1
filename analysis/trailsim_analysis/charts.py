"""Charts of trailsim's statistics (matplotlib, Agg backend, PNG files).

Every chart function takes rows from :mod:`trailsim_analysis.stats`, writes one
PNG and returns its path. Where the numbers a chart needs are missing (a model
or a key trailsim does not print yet), the chart still gets written and says
"not available" in place of the missing part.
"""

from __future__ import annotations

import math
import statistics
from collections import defaultdict
from pathlib import Path
from typing import Iterable

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402

from trailsim_analysis import stats as S  # noqa: E402

DPI = 110
MECH_COLORS = {"postponed": "#4c9a2a", "uncle": "#7fb3d5", "grand_uncle": "#2e86c1", "hash": "#c0392b"}
MECH_LABELS = {"postponed": "postponed-node register", "uncle": "uncle link", "grand_uncle": "grand-uncle link",
               "hash": "hash lookup (D, then T)"}
CONFIG_COLORS = ["#555555", "#e67e22", "#8e44ad", "#e74c3c", "#27ae60", "#2980b9", "#16a085"]


def _color(i: int) -> str:
    return CONFIG_COLORS[i % len(CONFIG_COLORS)]


def not_available(ax, what: str) -> None:
    """Marks an axes as empty, saying what is missing."""
    ax.set_xticks([])
    ax.set_yticks([])
    ax.text(0.5, 0.5, f"{what}:\nnot available", ha="center", va="center", transform=ax.transAxes,
            fontsize=11, color="#777777")


def _save(fig, out: str | Path) -> Path:
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=DPI, bbox_inches="tight")
    plt.close(fig)
    return out


def _groups(rows: Iterable[dict]) -> list[tuple[str, str]]:
    """(scene, ray type) pairs in report order."""
    seen = {(str(r["scene"]), str(r["ray_type"])) for r in rows}
    return sorted(seen, key=lambda g: (g[0], S.ray_sort_key(g[1])))


def _configs(rows: Iterable[dict]) -> list[str]:
    return sorted({str(r["config"]) for r in rows}, key=S.config_sort_key)


def _per_ray(value, rays) -> float | None:
    return S.ratio(value, rays)


# ---------------------------------------------------------------------------

def lookups_chart(rows: list[dict], out: str | Path) -> Path:
    """Stacked bars per scene and ray type: how the hash method's backtracks
    found their target (postponed register, uncle, grand uncle, hash lookup),
    per ray; next to it the same traversal with no blocks, where every
    backtrack is a hash lookup. The % above a bar is the share of lookups
    avoided."""
    hash_rows = [r for r in rows if r.get("method") == "hash" or str(r["config"]).startswith("hash[")]
    groups = _groups(hash_rows)
    fig, ax = plt.subplots(figsize=(max(6.0, 1.9 * len(groups) + 2), 4.6))
    ax.set_title("Backtrack targets by mechanism (hash method)")
    if not groups:
        not_available(ax, "lookups of the hash method")
        return _save(fig, out)
    configs = _configs(hash_rows)
    width = 0.8 / max(1, len(configs))
    drawn = set()
    any_bar = False
    for gi, (scene, ray) in enumerate(groups):
        for ci, cfg in enumerate(configs):
            r = next((x for x in hash_rows if (x["scene"], x["ray_type"], x["config"]) == (scene, ray, cfg)), None)
            x = gi + (ci - (len(configs) - 1) / 2) * width
            av = S.lookups_avoided(r.get("lookups")) if r else None
            if av is None or not r.get("rays"):
                ax.text(x, 0, "n/a", ha="center", va="bottom", fontsize=7, color="#777777", rotation=90)
                continue
            any_bar = True
            bottom = 0.0
            for mech in (*S.AVOIDING_MECHANISMS, "hash"):
                h = av[mech] / r["rays"]
                ax.bar(x, h, width * 0.92, bottom=bottom, color=MECH_COLORS[mech],
                       label=MECH_LABELS[mech] if mech not in drawn else None, edgecolor="white", linewidth=0.4)
                drawn.add(mech)
                bottom += h
            frac = av["avoided_fraction"]
            ax.text(x, bottom, f"{S.config_label(cfg)}\n{100 * frac:.0f}% avoided" if frac is not None else S.config_label(cfg),
                    ha="center", va="bottom", fontsize=7)
    ax.set_xticks(range(len(groups)))
    ax.set_xticklabels([f"{s}\n{t}" for s, t in groups])
    ax.set_ylabel("backtrack targets per ray")
    if any_bar:
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))
        ax.margins(y=0.18)
    else:
        not_available(ax, "lookup counts")
    return _save(fig, out)


def backtrack_chart(rows: list[dict], out: str | Path) -> Path:
    """Histogram of backtrack distances (0, 1, 2, 3+ levels) per method, one
    panel per scene and ray type, in backtracks per ray."""
    groups = _groups(rows)
    n = max(1, len(groups))
    cols = min(3, n)
    nrows = math.ceil(n / cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(4.6 * cols, 3.6 * nrows), squeeze=False)
    fig.suptitle("Backtrack distance (levels up to the postponed node)")
    configs = _configs(rows)
    width = 0.8 / max(1, len(configs))
    for i in range(nrows * cols):
        ax = axes[i // cols][i % cols]
        if i >= len(groups):
            if not groups and i == 0:
                not_available(ax, "backtrack counts")
            else:
                ax.axis("off")
            continue
        scene, ray = groups[i]
        ax.set_title(f"{scene} / {ray}", fontsize=10)
        drew = False
        for ci, cfg in enumerate(configs):
            r = next((x for x in rows if (x["scene"], x["ray_type"], x["config"]) == (scene, ray, cfg)), None)
            bt = r.get("backtracks") if r else None
            if not isinstance(bt, dict) or not r.get("rays"):
                continue
            ys = [(S.number(bt.get(b)) or 0.0) / r["rays"] for b in S.BACKTRACK_BINS]
            xs = [j + (ci - (len(configs) - 1) / 2) * width for j in range(len(S.BACKTRACK_BINS))]
            ax.bar(xs, ys, width * 0.92, color=_color(ci), label=S.config_label(cfg))
            drew = True
        if not drew:
            not_available(ax, "backtrack counts")
            continue
        ax.set_xticks(range(len(S.BACKTRACK_BINS)))
        ax.set_xticklabels(S.BACKTRACK_BINS)
        ax.set_xlabel("levels")
        ax.set_ylabel("backtracks per ray")
        if i == 0:
            ax.legend(fontsize=7)
    fig.tight_layout()
    return _save(fig, out)


def _regs_kernels(regs: dict | None) -> list[dict]:
    """The kernel list of a `trailsim regs --json` output or a bare regs.json."""
    if not isinstance(regs, dict):
        return []
    inner = regs.get("regs") if isinstance(regs.get("regs"), dict) else regs
    ks = inner.get("kernels")
    return [k for k in ks if isinstance(k, dict)] if isinstance(ks, list) else []


def state_bits_chart(rows: list[dict], scenes: dict[str, dict], out: str | Path, regs: dict | None = None) -> Path:
    """Per-ray state in bits for each method. Left: the registers that make up
    each method's state on each scene (stacked). Middle: total bits against
    the tree depth of each scene (a trail needs one bit per level). Right,
    when a register report is given: registers per thread of each CUDA kernel
    as ptxas reported them (32-bit registers)."""
    kernels = _regs_kernels(regs)
    ncols = 3 if regs is not None else 2
    fig, axes = plt.subplots(1, ncols, figsize=(5.2 * ncols, 4.4), squeeze=False)
    axes = axes[0]
    fig.suptitle("State per ray")
    # One state per (scene, config): the same for every ray type except the
    # stack, whose used depth differs; take the largest over ray types.
    by_sc: dict[tuple[str, str], dict] = {}
    for r in rows:
        sb = r.get("state_bits")
        if not isinstance(sb, dict) or S.number(sb.get("total")) is None:
            continue
        k = (str(r["scene"]), str(r["config"]))
        if k not in by_sc or S.number(sb["total"]) > S.number(by_sc[k]["total"]):
            by_sc[k] = sb
    configs = sorted({c for _, c in by_sc}, key=S.config_sort_key)
    scene_names = sorted({s for s, _ in by_sc})

    ax = axes[0]
    if not by_sc:
        not_available(ax, "state_bits_per_ray")
    else:
        ax.set_title("registers of the state (bits)", fontsize=10)
        reg_names: list[str] = []
        for sb in by_sc.values():
            for name in sb:
                if name != "total" and name not in reg_names:
                    reg_names.append(name)
        cmap = plt.get_cmap("tab20")
        labels = []
        for xi, (s, c) in enumerate((s, c) for s in scene_names for c in configs if (s, c) in by_sc):
            sb = by_sc[(s, c)]
            bottom = 0.0
            for ri, name in enumerate(reg_names):
                v = S.number(sb.get(name)) or 0.0
                if name == "stack_onchip":
                    continue  # a part of "stack", not added on top of it
                if v:
                    ax.bar(xi, v, 0.7, bottom=bottom, color=cmap(ri % 20), label=name if name not in labels else None)
                    if name not in labels:
                        labels.append(name)
                    bottom += v
            ax.text(xi, bottom, f"{S.number(sb['total']):.0f}", ha="center", va="bottom", fontsize=7)
        ticks = [(s, c) for s in scene_names for c in configs if (s, c) in by_sc]
        ax.set_xticks(range(len(ticks)))
        ax.set_xticklabels([f"{S.config_label(c)}" + (f"\n{s}" if len(scene_names) > 1 else "") for s, c in ticks],
                           rotation=30, ha="right", fontsize=8)
        ax.set_ylabel("bits per ray")
        ax.legend(fontsize=7)
        ax.margins(y=0.12)

    ax = axes[1]
    pts = [(S.scene_depth(scenes.get(s)), S.number(by_sc[(s, c)]["total"]), c) for s, c in by_sc]
    pts = [p for p in pts if p[0] is not None]
    if not pts:
        not_available(ax, "state bits against tree depth (bvh.depth)")
    else:
        ax.set_title("total state against tree depth", fontsize=10)
        markers = "os^Dv<>p"
        for ci, c in enumerate(configs):
            xs = sorted((d, b) for d, b, cc in pts if cc == c)
            if xs:
                # Open markers of different shapes and sizes: methods with equal
                # state (restart and hash without blocks) stay visible.
                ax.plot([x for x, _ in xs], [y for _, y in xs], "-", marker=markers[ci % len(markers)],
                        markersize=11 - 1.5 * (ci % 4), markerfacecolor="none", markeredgewidth=1.6,
                        color=_color(ci), label=S.config_label(c))
        ax.xaxis.set_major_locator(matplotlib.ticker.MaxNLocator(integer=True))
        ax.set_xlabel("tree depth (levels)")
        ax.set_ylabel("bits per ray")
        ax.legend(fontsize=7)

    if ncols == 3:
        ax = axes[2]
        if not kernels:
            not_available(ax, "ptxas registers per kernel")
        else:
            ax.set_title("CUDA kernels: registers per thread (ptxas)", fontsize=10)
            names = [f"{k.get('name', '?')} ({k.get('arch', '?')})" for k in kernels]
            vals = [S.number(k.get("registers")) or 0.0 for k in kernels]
            spills = [(S.number(k.get("spill_store_bytes")) or 0) + (S.number(k.get("spill_load_bytes")) or 0)
                      for k in kernels]
            ax.barh(range(len(kernels)), vals, color="#34495e")
            for i, (v, sp) in enumerate(zip(vals, spills)):
                ax.text(v, i, f" {v:.0f}" + (f"  spills {sp:.0f} B" if sp else ""), va="center", fontsize=7)
            ax.set_yticks(range(len(kernels)))
            ax.set_yticklabels(names, fontsize=7)
            ax.invert_yaxis()
            ax.set_xlabel("32-bit registers per thread")
            ax.margins(x=0.25)
    fig.tight_layout()
    return _save(fig, out)


def cycles_chart(rows: list[dict], out: str | Path) -> Path:
    """Cycles per ray of each method in the cycle model, grouped by scene and
    ray type."""
    have = [r for r in rows if S.number(r.get("cycles_per_ray")) is not None]
    groups = _groups(rows)
    configs = _configs(rows)
    fig, ax = plt.subplots(figsize=(max(6.0, 1.6 * len(groups) + 3), 4.4))
    ax.set_title("Cycles per ray (cycle model)")
    if not have:
        not_available(ax, "cycles per ray (trailsim replay --model cycle)")
        return _save(fig, out)
    width = 0.8 / max(1, len(configs))
    for ci, cfg in enumerate(configs):
        for gi, (scene, ray) in enumerate(groups):
            r = next((x for x in have if (x["scene"], x["ray_type"], x["config"]) == (scene, ray, cfg)), None)
            x = gi + (ci - (len(configs) - 1) / 2) * width
            if r is None:
                ax.text(x, 0, "n/a", ha="center", va="bottom", fontsize=6, color="#777777", rotation=90)
                continue
            ax.bar(x, r["cycles_per_ray"], width * 0.92, color=_color(ci), label=S.config_label(cfg) if gi == 0 else None)
            ax.text(x, r["cycles_per_ray"], f"{r['cycles_per_ray']:.0f}", ha="center", va="bottom", fontsize=6)
    ax.set_xticks(range(len(groups)))
    ax.set_xticklabels([f"{s}\n{t}" for s, t in groups])
    ax.set_ylabel("cycles per ray")
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    ax.margins(y=0.1)
    return _save(fig, out)


def relative_speed_chart(rel_rows: list[dict], out: str | Path) -> Path:
    """The relative-speed table as bars: speed-up over the stack baseline in
    cycles (cycle model) and in host rays/s (trailsim check)."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    fig.suptitle(f"Speed relative to {S.BASELINE} (> 1: faster)")
    groups = _groups(rel_rows)
    configs = _configs(rel_rows)
    width = 0.8 / max(1, len(configs))
    for ax, key, title in ((axes[0], "cycles_speedup", "cycle model: stack cycles/ray ÷ cycles/ray"),
                           (axes[1], "host_speedup", "host: rays/s ÷ stack rays/s (check)")):
        ax.set_title(title, fontsize=10)
        drew = False
        for ci, cfg in enumerate(configs):
            for gi, g in enumerate(groups):
                r = next((x for x in rel_rows if (x["scene"], x["ray_type"], x["config"]) == (*g, cfg)), None)
                v = r.get(key) if r else None
                if v is None:
                    continue
                ax.bar(gi + (ci - (len(configs) - 1) / 2) * width, v, width * 0.92, color=_color(ci + 1),
                       label=S.config_label(cfg) if not drew or gi == 0 else None)
                drew = True
        if not drew:
            not_available(ax, key.replace("_", " "))
            continue
        ax.axhline(1.0, color="black", linewidth=0.8)
        ax.set_xticks(range(len(groups)))
        ax.set_xticklabels([f"{s}\n{t}" for s, t in groups])
        handles, labels = ax.get_legend_handles_labels()
        uniq = dict(zip(labels, handles))
        ax.legend(uniq.values(), uniq.keys(), fontsize=7)
    fig.tight_layout()
    return _save(fig, out)


def speed_accuracy_points(rows: list[dict]) -> list[dict]:
    """One point per (scene, ray type, trace, model, setting), over its runs
    (one per sample seed and thread count, n the runs at one count; rows
    without a trace name pool their traces): the mean and the largest relative error in cycles per ray
    against the cycle model, the median simulated rays per host (CPU) second
    and speed-up over the cycle model, the mean error bound the model claims
    (None where it claims none), and the median wall-clock speed-up over the
    cycle model on one thread and on the most threads the runs had (with
    that count), None where no run had them."""
    groups: dict[tuple[str, str, str, str, str], list[dict]] = defaultdict(list)
    for r in rows:
        trace = Path(str(r["trace"])).name if r.get("trace") else ""
        groups[(str(r.get("scene")), str(r.get("ray_type")), trace, str(r.get("model")),
                str(r.get("setting") or "default"))].append(r)

    def vals(rs, key, positive=False):
        v = [S.number(r.get(key)) for r in rs]
        return [x for x in v if x is not None and (not positive or x > 0)]

    def median(v):
        return statistics.median(v) if v else None

    pts = []
    for (scene, ray_type, trace, model, setting), rs in sorted(groups.items()):
        errs, speeds, bounds = vals(rs, "rel_error"), vals(rs, "rays_per_second", True), vals(rs, "error_bound")
        ups, rays = vals(rs, "speedup_vs_cycle", True), vals(rs, "rays", True)
        counts = [int(t) for t in vals(rs, "threads", True)]
        most = max(counts) if counts else None
        on = {t: [r for r in rs if S.number(r.get("threads")) == t] for t in {1, most} if t}
        # Runs of one setting: one per seed at each thread count (the same
        # answer at every count), so n counts those at one count.
        per_count: dict = defaultdict(int)
        for r in rs:
            per_count[S.number(r.get("threads"))] += 1
        pts.append({"scene": scene, "ray_type": ray_type, "trace": trace, "rays": max(rays) if rays else None,
                    "model": model, "setting": setting, "n": max(per_count.values()),
                    "rel_error": statistics.fmean(errs) if errs else None,
                    "max_rel_error": max(errs) if errs else None,
                    "rays_per_second": median(speeds),
                    "speedup_vs_cycle": median(ups),
                    "error_bound": statistics.fmean(bounds) if bounds else None,
                    "max_error_bound": max(bounds) if bounds else None,
                    "wall_speedup_1_thread": median(vals(on.get(1, []), "wall_speedup_vs_cycle", True)),
                    "threads_most": most,
                    "wall_speedup_most_threads": median(vals(on.get(most, []), "wall_speedup_vs_cycle", True)),
                    "wall_rays_per_second_most_threads": median(vals(on.get(most, []), "wall_rays_per_second", True))})
    return pts


def speed_accuracy_chart(rows: list[dict], out: str | Path) -> Path:
    """Speed against accuracy of the unit models, one panel per scene and ray
    type: x the error in cycles per ray against the cycle model (%; the
    marker at the mean over the runs, the bar out to the largest), y
    simulated rays per host (CPU) second (log); dotted, the error bound the
    model claims (its 95% half-width); hollow, the same runs' rays per
    wall-clock second on the most threads they had."""
    pts = [p for p in speed_accuracy_points(rows) if p["rel_error"] is not None and p["rays_per_second"]]
    panels = sorted({(p["scene"], p["ray_type"], p["trace"]) for p in pts})
    ncol = min(2, max(1, len(panels)))
    nrow = max(1, (len(panels) + ncol - 1) // ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(7.2 * ncol, 4.8 * nrow), squeeze=False)
    if not pts:
        axes[0][0].set_title("Speed against accuracy of the models")
        not_available(axes[0][0], "error and speed of the models")
        return _save(fig, out)
    models = sorted({p["model"] for p in pts})
    for k, (scene, ray_type, trace) in enumerate(panels):
        ax = axes[k // ncol][k % ncol]
        mine = [p for p in pts if (p["scene"], p["ray_type"], p["trace"]) == (scene, ray_type, trace)]
        rays = max((p["rays"] or 0) for p in mine)
        ax.set_title(f"{scene}, {ray_type} rays" + (f", {trace}" if trace else "") +
                     (f", {rays:,.0f} rays" if rays else "") + ": speed against accuracy", fontsize=9)
        bound_drawn = wall_drawn = False
        # The x range holds the sampled points and their bounds; a point
        # further right (the functional model, 7-23% off) sits at the edge.
        reach = [100 * max(p["max_rel_error"] or 0, p["error_bound"] or 0) for p in mine if p["model"] != "functional"]
        right = max(2.0, 1.15 * max(reach)) if reach else None
        ref = next((p for p in mine if p["model"] == "cycle"), None)
        if ref is not None and ref["rays_per_second"]:
            # The target: 20 times the cycle model's speed, under 1% error.
            ax.axhline(20 * ref["rays_per_second"], color="#999999", linestyle="--", linewidth=0.8)
            ax.axvline(1.0, color="#999999", linestyle="--", linewidth=0.8)
            ax.text(1.02, 20 * ref["rays_per_second"], " 20x the cycle model, 1% error", fontsize=7, color="#777777",
                    va="bottom")
        for p in mine:
            c = _color(models.index(p["model"]) + 1)
            x, y = 100 * p["rel_error"], p["rays_per_second"]
            if right is not None and x > right:
                ax.plot([right], [y], ">", markersize=8, color=c)
                ax.annotate(f"{p['model']} {x:.1f}% ", (right, y), fontsize=7, ha="right", va="bottom")
                continue
            xmax = 100 * (p["max_rel_error"] if p["max_rel_error"] is not None else p["rel_error"])
            ax.errorbar([x], [y], xerr=[[0], [max(0.0, xmax - x)]], fmt="o", markersize=7, color=c, capsize=3)
            if p["error_bound"] is not None:
                ax.hlines(y, 0, 100 * p["error_bound"], colors=c, linestyles=":")
                ax.plot([100 * p["error_bound"]], [y], "|", markersize=12, color=c)
                bound_drawn = True
            label = p["model"] + ("" if p["setting"] in ("default", "reference") else f" {p['setting']}")
            if p["speedup_vs_cycle"]:
                label += f" ({p['speedup_vs_cycle']:.1f}x"
                if p.get("threads_most") and p["threads_most"] > 1 and p.get("wall_speedup_most_threads"):
                    label += f", wall {p['wall_speedup_most_threads']:.1f}x on {p['threads_most']} threads"
                label += ")"
            # The same runs on the most threads, in wall-clock rays per
            # second: a hollow marker above, joined to the point.
            yw = p.get("wall_rays_per_second_most_threads")
            if p.get("threads_most") and p["threads_most"] > 1 and yw:
                ax.plot([x, x], [y, yw], color=c, linewidth=0.6)
                ax.plot([x], [yw], "o", markersize=7, markerfacecolor="none", color=c)
                wall_drawn = True
            ax.annotate(" " + label, (x, y), fontsize=7)
        ax.set_yscale("log")
        ax.set_xlabel("error in cycles per ray vs the cycle model (%): mean, bar to the largest")
        ax.set_ylabel("simulated rays per second (filled: CPU, hollow: wall clock)")
        ax.set_xlim(left=min(-0.2, ax.get_xlim()[0]))
        if right is not None:
            ax.set_xlim(right=right * 1.05)
        ax.grid(True, which="both", alpha=0.3)
        notes = (["dotted: the 95% error bound the model claims"] if bound_drawn else []) + \
            (["hollow: rays per wall-clock second on the most threads"] if wall_drawn else [])
        if notes:
            ax.text(0.99, 0.02, "; ".join(notes), transform=ax.transAxes, ha="right", va="bottom", fontsize=7,
                    color="#777777")
    for k in range(len(panels), nrow * ncol):
        axes[k // ncol][k % ncol].axis("off")
    missing = sorted({str(r.get("model")) for r in rows} - set(models))
    if missing:
        fig.text(0.99, 0.005, "no cycles/ray to compare: " + ", ".join(missing), ha="right", va="bottom", fontsize=7,
                 color="#777777")
    fig.tight_layout()
    return _save(fig, out)


def draw_all(ds: S.Dataset, out_dir: str | Path) -> dict[str, Path]:
    """Every chart of a dataset into OUT_DIR; name -> PNG path."""
    out_dir = Path(out_dir)
    rows = S.method_rows(ds)
    return {
        "cycles_per_ray": cycles_chart(rows, out_dir / "cycles_per_ray.png"),
        "lookups": lookups_chart(rows, out_dir / "lookups_by_mechanism.png"),
        "backtracks": backtrack_chart(rows, out_dir / "backtrack_distance.png"),
        "state_bits": state_bits_chart(rows, ds.scenes(), out_dir / "state_bits.png", regs=ds.regs()),
        "relative_speed": relative_speed_chart(S.relative_speed_rows(rows), out_dir / "relative_speed.png"),
        "speed_accuracy": speed_accuracy_chart(S.speed_accuracy_rows(ds), out_dir / "speed_accuracy.png"),
    }
