"""Readings of the what-ifs: one paragraph per sweep that says in words what
its chart shows, computed from the sweep's table (sweep_output.build_table).

Nothing here is a written-down conclusion: every method named, every
crossing and every percentage is worked out from the numbers, so the text
follows the table when the scene, the resolution or the model change. The
six ready-made sweeps (analysis/sweeps/) have a reader each; any other sweep
gets :func:`generic`, which names the lowest series at the ends of each
chart's x axis.

    reading(name, df, charts) -> str
"""

from __future__ import annotations

import math
from typing import Any, Callable

import pandas as pd

from trailsim_analysis import stats as S
from trailsim_analysis import sweep_output as O

#: Within this fraction of the value at the largest x counts as "saturated"
#: (rays_in_flight).
SATURATION = 0.10
#: A step that changes cycles per ray by less than this fraction "changes
#: little" (building_blocks).
SMALL_STEP = 0.01
#: Two cycles per ray within this fraction of each other are a tie.
TIE = 0.005


# ---------------------------------------------------------------------------
# Helpers

def _ok(df: pd.DataFrame) -> pd.DataFrame:
    return df[df["status"] == "ok"] if "status" in df.columns else df


def _col(df: pd.DataFrame, name: str) -> str | None:
    return O._column(df, name, prefer_config=True)


def _f(v: float, digits: int | None = None) -> str:
    """A number with `digits` decimals; by default (cycles per ray) 2 below
    10, else 1, so that small figures keep three significant digits."""
    if digits is None:
        digits = 2 if abs(v) < 10 else 1
    return f"{v:,.{digits}f}"


def _sig(v: float) -> str:
    """Three significant digits (slopes, which may be far below 1)."""
    return f"{v:.3g}"


def _signed(v: float, digits: int | None = None) -> str:
    return ("+" if v >= 0 else "-") + _f(abs(v), digits)


def _x(v: Any) -> str:
    try:
        fv = float(v)
    except (TypeError, ValueError):
        return str(v)
    return str(int(fv)) if fv.is_integer() else f"{fv:g}"


def _pct(frac: float) -> str:
    p = 100 * frac
    return f"{p:.1f}%" if abs(p) < 10 else f"{p:.0f}%"


def _times(r: float) -> str:
    return f"{r:.2f}×"


def _join(items: list[str]) -> str:
    items = [str(i) for i in items]
    if len(items) <= 1:
        return "".join(items)
    return ", ".join(items[:-1]) + " and " + items[-1]


def _rays(df: pd.DataFrame) -> list[str]:
    if "ray_type" not in df.columns:
        return [""]
    return sorted({str(r) for r in df["ray_type"].dropna()}, key=S.ray_sort_key)


def _of_ray(df: pd.DataFrame, ray: str) -> pd.DataFrame:
    return df[df["ray_type"] == ray] if ray and "ray_type" in df.columns else df


def _lead(ray: str) -> str:
    return f"{ray.capitalize()} rays: " if ray else ""


def _sentence(ray: str, text: str) -> str:
    """"Primary rays: TEXT", or TEXT with a capital when there is no ray type."""
    text = text.strip()
    return _lead(ray) + text if ray else text[:1].upper() + text[1:]


def _label(df: pd.DataFrame, idx, col: str) -> str:
    lab = f"{col}_label"
    if lab in df.columns and isinstance(df.at[idx, lab], str):
        return df.at[idx, lab]
    return _x(df.at[idx, col])


def _pivot(sub: pd.DataFrame, xcol: str, series: str, y: str) -> pd.DataFrame:
    """Mean of statistic y (a column or "A / B") per numeric x (rows, sorted)
    and series value (columns, in the table's order); NaN where missing."""
    vals = O._values(sub, y)
    if vals is None or xcol not in sub.columns or series not in sub.columns:
        return pd.DataFrame()
    t = pd.DataFrame({"x": pd.to_numeric(sub[xcol], errors="coerce"), "s": sub[series].astype(str), "y": vals})
    t = t.dropna()
    if t.empty:
        return pd.DataFrame()
    pv = t.pivot_table(index="x", columns="s", values="y", aggfunc="mean").sort_index()
    return pv[[c for c in dict.fromkeys(t["s"]) if c in pv.columns]]


def _runs(xs: list, winners: list[str]) -> list[tuple[str, list]]:
    """Consecutive x with the same winner: [(winner, [x, ...]), ...]."""
    out: list[tuple[str, list]] = []
    for x, w in zip(xs, winners):
        if out and out[-1][0] == w:
            out[-1][1].append(x)
        else:
            out.append((w, [x]))
    return out


def _lowest(row: pd.Series) -> tuple[str, float] | None:
    r = row.dropna()
    if r.empty:
        return None
    return str(r.idxmin()), float(r.min())


def _runner_up(row: pd.Series) -> tuple[str, float] | None:
    """The second lowest and how much above the lowest it is (a fraction)."""
    r = row.dropna().sort_values()
    if len(r) < 2 or r.iloc[0] <= 0:
        return None
    return str(r.index[1]), float(r.iloc[1] / r.iloc[0] - 1)


# ---------------------------------------------------------------------------
# The six ready-made what-ifs

def memory_latency(df: pd.DataFrame) -> str | None:
    """Which method is fastest at each memory latency, by how much, and how
    many cycles per ray each extra cycle of latency costs each method."""
    ok = _ok(df)
    xcol = _col(df, "memory.latency")
    if xcol is None or ok.empty:
        return None
    out = []
    for ray in _rays(ok):
        pv = _pivot(_of_ray(ok, ray), xcol, "method", "cycles_per_ray")
        pv = pv.dropna(how="all")
        if pv.empty:
            continue
        xs = list(pv.index)
        wins = [_lowest(pv.loc[x]) for x in xs]
        runs = _runs(xs, [w[0] for w in wins])
        x0, x1 = xs[0], xs[-1]
        if len(runs) == 1:
            s = (f"{runs[0][0]} is fastest at every memory latency from {_x(x0)} to {_x(x1)} cycles"
                 if len(xs) > 1 else f"{runs[0][0]} is fastest at memory latency {_x(x0)}")
        else:
            s = "the fastest method changes with the latency: " + "; ".join(
                f"{w} at {_join([_x(x) for x in xr])}" for w, xr in runs)
        one = len(runs) == 1
        s += f" ({'' if one else wins[0][0] + ' '}{_f(wins[0][1])} cycles/ray at {_x(x0)}"
        s += f", {'' if one else wins[-1][0] + ' '}{_f(wins[-1][1])} at {_x(x1)})" if len(xs) > 1 else ")"
        ru0, ru1 = _runner_up(pv.loc[x0]), _runner_up(pv.loc[x1])
        if ru0 and ru1 and len(xs) > 1 and ru0[0] == ru1[0]:
            s += f"; the runner-up, {ru0[0]}, is {_pct(ru0[1])} slower at {_x(x0)} and {_pct(ru1[1])} at {_x(x1)}"
        elif ru0 and ru1 and len(xs) > 1:
            s += (f"; the runner-up is {ru0[0]} at {_x(x0)} ({_pct(ru0[1])} slower) and {ru1[0]} at {_x(x1)} "
                  f"({_pct(ru1[1])} slower)")
        elif ru0:
            s += f"; the runner-up, {ru0[0]}, is {_pct(ru0[1])} slower"
        s += "."
        if len(xs) > 1:
            per = 100 if float(x1) - float(x0) >= 100 else 1  # cycles/ray per 100 cycles of latency, or per 1
            slope = (per * (pv.loc[x1] - pv.loc[x0]) / (float(x1) - float(x0))).dropna()
            if len(slope):
                items = [f"{_sig(v)} to {m}" for m, v in slope.items()]
                items[0] = items[0].replace(" to ", " cycles/ray to ", 1)
                s += (" Every 100 extra cycles of latency add " if per == 100
                      else " Each extra cycle of latency adds ") + _join(items)
                if len(slope) > 1 and slope.max() > 1.01 * slope.min():
                    most = [m for m, v in slope.items() if v >= 0.99 * slope.max()]
                    least = [m for m, v in slope.items() if v <= 1.01 * slope.min()]
                    s += f", so {_join(most)} suffer{'s' if len(most) == 1 else ''} most from slow memory and " \
                         f"{_join(least)} least"
                elif len(slope) > 1:
                    s += ": all within 1% of each other"
                s += "."
        if "hash" in pv.columns and "stack" in pv.columns:
            r = (pv["hash"] / pv["stack"]).dropna()
            if len(r) > 1:
                s += (f" Hash takes {_times(r.iloc[0])} the stack's cycles at {_x(r.index[0])} and "
                      f"{_times(r.iloc[-1])} at {_x(r.index[-1])}.")
            elif len(r) == 1:
                s += f" Hash takes {_times(r.iloc[0])} the stack's cycles."
        out.append(_sentence(ray, s))
    return " ".join(out) or None


def rays_in_flight(df: pd.DataFrame) -> str | None:
    """How much more rays in flight buy each method, from how many slots on
    the curve flattens, and which method is fastest at each end."""
    ok = _ok(df)
    xcol = _col(df, "unit.ray_slots")
    if xcol is None or ok.empty:
        return None
    out = []
    for ray in _rays(ok):
        pv = _pivot(_of_ray(ok, ray), xcol, "method", "cycles_per_ray").dropna(how="all")
        if len(pv) < 2:
            continue
        xs = list(pv.index)
        x0, x1 = xs[0], xs[-1]
        fall = (pv.loc[x0] / pv.loc[x1]).dropna()
        s = (f"from {_x(x0)} to {_x(x1)} rays in flight, cycles/ray fall "
             + _join([f"{v:.1f}× for {m}" for m, v in fall.items()]))
        sat: dict[Any, list[str]] = {}
        for m in pv.columns:
            col = pv[m].dropna()
            if col.empty or x1 not in col.index:
                continue
            first = next(x for x in col.index if col[x] <= (1 + SATURATION) * col[x1])
            sat.setdefault(first, []).append(m)
        if sat:
            groups = sorted(sat.items(), key=lambda kv: float(kv[0]))
            early = [(x, ms) for x, ms in groups if x != x1]
            late = [m for x, ms in groups if x == x1 for m in ms]
            if not early:
                s += (f"; no method comes within {_pct(SATURATION)} of its {_x(x1)}-slot figure with fewer "
                      f"slots: the curve has not flattened by {_x(x1)}")
            elif len(groups) == 1:
                s += (f"; every method is within {_pct(SATURATION)} of its {_x(x1)}-slot figure from "
                      f"{_x(groups[0][0])} slots on")
            else:
                s += (f"; within {_pct(SATURATION)} of the {_x(x1)}-slot figure from "
                      + _join([f"{_x(x)} slots ({_join(ms)})" for x, ms in early])
                      + (f", {_join(late)} only at {_x(x1)}" if late else ""))
        prev = xs[-2]
        last = (1 - pv.loc[x1] / pv.loc[prev]).dropna()
        if len(last):
            gain, loss = last[last >= 0.001], last[last <= -0.001]
            bits = []
            if len(gain):
                bits.append(f"still saves {_join([f'{_pct(v)} ({m})' for m, v in gain.items()])}")
            if len(loss):
                bits.append(f"makes {_join([f'{m} {_pct(-v)} slower' for m, v in loss.items()])}")
            flat = [m for m in last.index if m not in gain.index and m not in loss.index]
            if flat:
                bits.append(f"changes {_join(flat)} by less than 0.1%")
            s += f"; the last step, {_x(prev)} to {_x(x1)} slots, " + ", ".join(bits)
        wins = [_lowest(pv.loc[x]) for x in xs]
        names = {w[0] for w in wins if w}
        if len(names) == 1:
            s += (f". The fastest at every count is {wins[0][0]} ({_f(wins[0][1])} cycles/ray at {_x(x0)}, "
                  f"{_f(wins[-1][1])} at {_x(x1)}).")
        else:
            s += (". The fastest method changes with the count: "
                  + "; ".join(f"{w} at {_join([_x(x) for x in xr])}" for w, xr in _runs(xs, [w[0] for w in wins]))
                  + ".")
        out.append(_sentence(ray, s))
    return " ".join(out) or None


def hash_placement(df: pd.DataFrame) -> str | None:
    """What the hash tables on chip save against the tables in memory, with
    and without the blocks, and how much of that the blocks alone recover."""
    ok = _ok(df)
    xcol, pcol = _col(df, "memory.latency"), _col(df, "hash.placement")
    if xcol is None or pcol is None or ok.empty or "blocks" not in ok.columns:
        return None
    out = []
    for ray in _rays(ok):
        sub = _of_ray(ok, ray)
        curves: dict[str, dict[str, pd.Series]] = {}
        labels: dict[str, str] = {}
        for idx in sub.index:
            labels.setdefault(str(sub.at[idx, "blocks"]), _label(sub, idx, "blocks"))
        for b in labels:
            pv = _pivot(sub[sub["blocks"].astype(str) == b], xcol, pcol, "cycles_per_ray")
            if "memory" in pv.columns and "sram" in pv.columns:
                curves[b] = {"memory": pv["memory"], "sram": pv["sram"]}
        if not curves:
            continue
        parts = []
        for b, c in curves.items():
            save = (1 - c["sram"] / c["memory"]).dropna()
            if save.empty:
                continue
            what = f"by {_pct(save.iloc[0])} at memory latency {_x(save.index[0])}"
            if len(save) > 1:
                what += f" and {_pct(save.iloc[-1])} at {_x(save.index[-1])}"
            parts.append(f"{what} with {labels[b]}")
        if not parts:
            continue
        s = "the hash tables on chip (sram) instead of in memory cut cycles/ray " + "; ".join(parts) + "."
        if "none" in curves:
            base = curves["none"]
            for b, c in curves.items():
                if b == "none":
                    continue
                gain = base["memory"] - base["sram"]
                rec = ((base["memory"] - c["memory"]) / gain.where(gain > 0)).dropna()
                if len(rec):
                    s += (f" With the tables in memory, {labels[b]} alone recovers {_pct(rec.iloc[0])} of that gain "
                          f"at {_x(rec.index[0])}" + (f" and {_pct(rec.iloc[-1])} at {_x(rec.index[-1])}"
                                                      if len(rec) > 1 else "") + ".")
                still = (1 - c["sram"] / base["sram"]).dropna()
                if len(still):
                    s += (f" With the tables on chip, {labels[b]} still saves {_pct(still.iloc[-1])} of the "
                          f"cycles at {_x(still.index[-1])}.")
        out.append(_sentence(ray, s))
    return " ".join(out) or None


def building_blocks(df: pd.DataFrame) -> str | None:
    """What each building block of the hash method takes off the lookups and
    the cycles, which step matters most, and whether the best hash
    configuration beats the stack."""
    ok = _ok(df)
    if ok.empty or "method" not in ok.columns:
        return None
    out = []
    for ray in _rays(ok):
        sub = _of_ray(ok, ray)
        h = sub[sub["method"] == "hash"]
        if h.empty:
            continue
        cyc = pd.to_numeric(h["cycles_per_ray"], errors="coerce") if "cycles_per_ray" in h.columns else None
        if cyc is None or cyc.isna().all():
            continue
        lk = O._values(h, "lookups.hash / rays")
        labs = [_label(h, i, "blocks") for i in h.index]
        c = list(cyc)
        ln = list(lk) if lk is not None else [float("nan")] * len(c)
        s = ""
        if len(c) > 1:
            if not math.isnan(ln[0]) and not math.isnan(ln[-1]):
                s = (f"hash lookups per ray fall from {_f(ln[0], 2)} ({labs[0]}) to {_f(ln[-1], 2)} ({labs[-1]})"
                     + (f", {_pct(1 - ln[-1] / ln[0])} fewer" if ln[0] > 0 else "")
                     + f", and cycles/ray from {_f(c[0])} to {_f(c[-1])}")
            else:
                s = f"cycles/ray go from {_f(c[0])} ({labs[0]}) to {_f(c[-1])} ({labs[-1]})"
            steps = [(labs[i], ln[i] - ln[i - 1], c[i] - c[i - 1], (c[i] - c[i - 1]) / c[i - 1] if c[i - 1] else 0.0)
                     for i in range(1, len(c))]
            key = (lambda t: t[1]) if not any(math.isnan(t[1]) for t in steps) else (lambda t: t[2])
            big = min(steps, key=key)
            s += (f"; the largest step is {big[0]} ("
                  + (f"{_signed(big[1], 2)} lookups/ray, " if not math.isnan(big[1]) else "")
                  + f"{_signed(big[2])} cycles/ray)")
            small = [t[0] for t in steps if abs(t[3]) < SMALL_STEP]
            if small:
                s += f"; {_join(small)} change{'s' if len(small) == 1 else ''} cycles/ray by less than {_pct(SMALL_STEP)}"
            s += "."
        st = sub[sub["method"] == "stack"]
        stc = pd.to_numeric(st["cycles_per_ray"], errors="coerce").dropna() if not st.empty else pd.Series(dtype=float)
        ibest = min(range(len(c)), key=lambda i: c[i] if not math.isnan(c[i]) else float("inf"))
        if len(stc):
            sv = float(stc.mean())
            lead = f" The best hash configuration, {labs[ibest]} at {_f(c[ibest])} cycles/ray,"
            if abs(c[ibest] - sv) <= TIE * sv:
                s += f"{lead} ties with the stack's {_f(sv)} (within {_pct(TIE)})."
            elif c[ibest] < sv:
                s += f"{lead} is {_pct(1 - c[ibest] / sv)} faster than the stack ({_f(sv)})."
            else:
                s += f"{lead} takes {_times(c[ibest] / sv)} the stack's {_f(sv)}: the stack stays faster."
        out.append(_sentence(ray, s))
    return " ".join(out) or None


def stack_entries(df: pd.DataFrame) -> str | None:
    """Where the stack's on-chip state overtakes the hash method's, what the
    stack's spills cost, and the two compared at equal on-chip state."""
    ok = _ok(df)
    xcol = _col(df, "stack.onchip_entries")
    if xcol is None or ok.empty or "method" not in ok.columns:
        return None
    out = []
    for ray in _rays(ok):
        sub = _of_ray(ok, ray)
        bits = _pivot(sub, xcol, "method", "state_bits_onchip")
        cyc = _pivot(sub, xcol, "method", "cycles_per_ray")
        if "stack" not in bits.columns:
            continue
        sb = bits["stack"].dropna()
        hb = float(bits["hash"].dropna().mean()) if "hash" in bits.columns and bits["hash"].notna().any() else None
        sc = cyc["stack"].dropna() if "stack" in cyc.columns else pd.Series(dtype=float)
        hc = float(cyc["hash"].dropna().mean()) if "hash" in cyc.columns and cyc["hash"].notna().any() else None
        if sb.empty:
            continue
        xs = list(sb.index)
        s = ""
        if hb is not None:
            above = [x for x in xs if sb[x] > hb]
            if not above:
                s = (f"the stack's on-chip state stays below the hash method's {_f(hb, 0)} bits up to "
                     f"{_x(xs[-1])} entries ({_f(sb[xs[-1]], 0)} bits)")
            elif above[0] == xs[0]:
                s = (f"the stack's on-chip state is above the hash method's {_f(hb, 0)} bits already at "
                     f"{_x(xs[0])} entries ({_f(sb[xs[0]], 0)} bits)")
            else:
                xb = above[0]
                xa = xs[xs.index(xb) - 1]
                ba, bb = float(sb[xa]), float(sb[xb])
                per = (bb - ba) / (float(xb) - float(xa))
                cross = float(xa) + (hb - ba) / per if per > 0 else float(xb)
                s = (f"the stack's on-chip state overtakes the hash method's {_f(hb, 0)} bits between {_x(xa)} "
                     f"entries ({_f(ba, 0)} bits) and {_x(xb)} ({_f(bb, 0)} bits), at about {cross:.1f} entries "
                     f"({_f(per, 0)} bits per entry)")
        else:
            s = (f"the stack's on-chip state grows from {_f(sb[xs[0]], 0)} bits at {_x(xs[0])} entries to "
                 f"{_f(sb[xs[-1]], 0)} at {_x(xs[-1])}")
        if len(sc) > 1:
            c0, c1 = float(sc.iloc[0]), float(sc.iloc[-1])
            extra = c0 / c1 - 1 if c1 else 0.0
            if abs(extra) < 0.001:
                s += (f". With {_x(sc.index[0])} entries the stack's cycles/ray ({_f(c0)}) are within 0.1% of those "
                      f"with {_x(sc.index[-1])}: its spills to memory barely cost anything here")
            else:
                s += (f". With {_x(sc.index[0])} entries the stack's spills cost {_pct(extra)} "
                      f"{'more' if extra > 0 else 'fewer'} cycles/ray than with {_x(sc.index[-1])} "
                      f"({_f(c0)} against {_f(c1)})")
        if hb is not None and hc is not None and len(sc):
            fit = [x for x in xs if sb[x] <= hb and x in sc.index]
            if fit:
                x = fit[-1]
                cv = float(sc[x])
                s += (f". At {_x(x)} entries, the most that fit in the hash method's state, the stack takes "
                      f"{_f(cv)} cycles/ray against hash's {_f(hc)}: "
                      + (f"a tie (within {_pct(TIE)})" if abs(cv - hc) <= TIE * max(cv, hc)
                         else "the stack is faster" if cv < hc else "hash is faster"))
            else:
                s += (f". No entry count keeps the stack within the hash method's state; hash takes {_f(hc)} "
                      f"cycles/ray against the stack's {_f(float(sc.iloc[0]))} at {_x(sc.index[0])} entries")
        out.append(_sentence(ray, s + "."))
    return " ".join(out) or None


def equal_cost(df: pd.DataFrame) -> str | None:
    """At equal on-chip ray state: the fastest method at the smallest and the
    largest budget and its lead over the runner-up, each method against the
    stack at both ends, where the fastest method changes, and the slots each
    gets at the smallest budget."""
    ok = _ok(df)
    xcol = _col(df, "unit.state_budget_bits")
    if xcol is None or ok.empty:
        return None
    out = []
    for ray in _rays(ok):
        sub = _of_ray(ok, ray)
        pv = _pivot(sub, xcol, "method", "cycles_per_ray").dropna(how="all")
        if pv.empty:
            continue
        xs = list(pv.index)
        winners = []
        for x in xs:
            # Within TIE of the runner-up is no win: the fastest method
            # "changes" only where one really leads.
            lo, ru = _lowest(pv.loc[x]), _runner_up(pv.loc[x])
            winners.append("" if not lo else f"a tie ({', '.join(sorted((lo[0], ru[0])))})" if ru and ru[1] <= TIE
                           else lo[0])
        parts = []
        for x in ([xs[0], xs[-1]] if len(xs) > 1 else [xs[0]]):
            lo, ru = _lowest(pv.loc[x]), _runner_up(pv.loc[x])
            if not lo:
                continue
            t = f"at {_x(x)} bits {lo[0]} is fastest ({_f(lo[1])} cycles/ray"
            if ru:
                t += f", {ru[0]} {_pct(ru[1])} slower" + (f": a tie within {_pct(TIE)}" if ru[1] <= TIE else "")
            t += ")"
            if "stack" in pv.columns and pv.loc[x].notna().get("stack", False):
                st = float(pv.loc[x, "stack"])
                vs = [f"{m} {_signed(100 * (st / float(pv.loc[x, m]) - 1), 1)}%" for m in pv.columns
                      if m != "stack" and pd.notna(pv.loc[x, m])]
                if vs:
                    t += "; rays/s against the stack: " + _join(vs)
            parts.append(t)
        runs = _runs(xs, winners)
        if len(runs) > 1:
            parts.append("the lead changes: " + _join([f"{m or 'no result'} from {_x(r[0])} bits" for m, r in runs]))
        if "slots.count" in sub.columns:
            first = sub[sub[xcol] == xs[0]].groupby("method")["slots.count"].first().dropna()
            if len(first):
                parts.append(f"at {_x(xs[0])} bits the slots are " + _join([f"{int(v)} for {m}" for m, v in first.items()]))
        if parts:
            out.append(_sentence(ray, "; ".join(parts) + "."))
    return " ".join(out) or None


# ---------------------------------------------------------------------------

def generic(df: pd.DataFrame, charts: list[dict]) -> str | None:
    """Any sweep: for each chart, statistic and panel, the series with the
    lowest value at the smallest and at the largest x."""
    out = []
    for spec in charts or []:
        data, info = O.chart_data(df, spec)
        if data.empty:
            continue
        for y in info["ys"]:
            for panel in dict.fromkeys(data["panel"]):
                sub = data[(data["panel"] == panel) & (data["y_name"] == y)].dropna(subset=["y"])
                sub = sub[~sub["all_x"].astype(bool)]
                if sub.empty:
                    continue
                xs = list(dict.fromkeys(sub["x"]))
                try:
                    xs = sorted(xs, key=float)
                except (TypeError, ValueError):
                    pass
                ends = [xs[0]] if len(xs) == 1 else [xs[0], xs[-1]]
                bits = []
                for x in ends:
                    g = sub[sub["x"] == x].groupby("series")["y"].mean()
                    if g.empty:
                        continue
                    xl = sub[sub["x"] == x]["x_label"].dropna()
                    bits.append(f"at {info['x'] and O._key_of(info['x'])} {xl.iloc[0] if len(xl) else _x(x)} "
                                f"{g.idxmin()} ({_f(float(g.min()), 2)})")
                if bits:
                    lead = f"{panel}: " if panel else ""
                    out.append(f"{lead}lowest {y} " + "; ".join(bits) + ".")
    return " ".join(out) or None


READERS: dict[str, Callable[[pd.DataFrame], str | None]] = {
    "memory_latency": memory_latency,
    "rays_in_flight": rays_in_flight,
    "hash_placement": hash_placement,
    "building_blocks": building_blocks,
    "stack_entries": stack_entries,
    "equal_cost": equal_cost,
}


def reading(name: str, df: pd.DataFrame, charts: list[dict] | None = None) -> str:
    """The paragraph for sweep `name` from its table: the sweep's own reader
    when it has one, else :func:`generic` over its charts; failed and pending
    points are said, and left out of the numbers."""
    if df is None or df.empty:
        return "This what-if has no points."
    st = df["status"] if "status" in df.columns else pd.Series(["ok"] * len(df))
    n, n_ok = len(df), int((st == "ok").sum())
    n_failed, n_pending = int((st == "failed").sum()), int((st == "pending").sum())
    if n_ok == 0:
        return (f"No point of this what-if has a result ({n_failed} failed, {n_pending} not run of {n}): "
                f"nothing to read.")
    text = None
    fn = READERS.get(name)
    if fn is not None:
        try:
            text = fn(df)
        except Exception as err:  # a reading must never sink a report
            text = None
            note = f" (the {name} reading failed: {type(err).__name__}: {err})"
        else:
            note = ""
    else:
        note = ""
    if not text:
        text = generic(df, charts or []) or "The table has no numbers the charts draw."
    text += note
    if n_failed or n_pending:
        text += (f" ({n_failed} failed and {n_pending} not-run point(s) of {n} are left out: "
                 f"the reading covers the other {n_ok}.)")
    return text
