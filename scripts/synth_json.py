#!/usr/bin/env python3
"""Turns a Yosys log of scripts/synth.sh into the block's JSON, and the
block JSONs of a folder into summary/summary.json and .md (README.md,
"Synthesis"). Standard library only.

Conventions (also in every JSON, key "convention"):
- transistors: static CMOS, complementary pull-up and pull-down networks
  (Weste and Harris, "CMOS VLSI Design", 4th ed., ch. 1 and 9): 2 per input
  of a single-stage inverting gate (NOT 2, NAND2 and NOR2 4, AOI3 and OAI3 6,
  AOI4 and OAI4 8), plus an output or input inverter (2) for AND2, OR2,
  ANDNOT, ORNOT (6); XOR2 and XNOR2 12 (complementary, with input
  inverters); MUX2 12 (AOI22 with inverters); a D flip-flop 24 (static
  master-slave, transmission gates), 12 more for an enable (a MUX2 on D), 6
  more for a synchronous reset or set, 4 more for an asynchronous one.
- gate equivalents: transistors / 4 (one GE is a two-input NAND).
- logic depth: `ltp -noff`, the longest path in cells between registers,
  inputs and outputs (each generic cell one level).
- path delay: the cells of that path by the method of logical effort
  (Sutherland, Sproull and Harris, "Logical Effort", 1999): a stage's delay
  is g h + p in units of tau, with logical effort g and parasitic delay p
  of its gate (inverter 1, 1; NAND2 4/3, 2; NOR2 5/3, 2; XOR2 4, 4;
  MUX2 2, 4; AOI21/OAI21 2, 3; AOI22/OAI22 2, 4; AND2 and OR2 as NAND2 and
  NOR2 each driving an inverter, the stage effort split) and every gate
  driving four of its kind (h = 4), so an inverter is one FO4 (5 tau).
- one cycle at 1 GHz: FO4 = 360 ps x the drawn gate length in um, the rule
  of thumb Hrishikesh et al. use ("The Optimal Logic Depth per Pipeline
  Stage is 6 to 8 FO4 Inverter Delays", ISCA 2002), at 28 nm (the GTX Titan
  X's node, DESIGN.md) and 45 nm; 5 FO4 of each cycle are set aside for the
  flip-flops, clock skew and wires (an assumption). Wire delay beyond that
  and the fan-out actually in the netlist are not modelled.
"""
import argparse
import json
import os
import re
import sys

TRANSISTORS = {
    "$_NOT_": 2, "$_BUF_": 4, "$_NAND_": 4, "$_NOR_": 4, "$_AND_": 6, "$_OR_": 6,
    "$_ANDNOT_": 6, "$_ORNOT_": 6, "$_XOR_": 12, "$_XNOR_": 12, "$_MUX_": 12, "$_NMUX_": 10,
    "$_AOI3_": 6, "$_OAI3_": 6, "$_AOI4_": 8, "$_OAI4_": 8,
}
CONVENTION = ("transistors: static CMOS per generic cell (NOT 2, NAND/NOR 4, AND/OR/ANDNOT/ORNOT 6, "
              "AOI3/OAI3 6, AOI4/OAI4 8, XOR/XNOR 12, MUX 12, NMUX 10; D flip-flop 24, +12 with enable, "
              "+6 with synchronous reset or set, +4 with asynchronous reset); gate equivalents = transistors / 4 "
              "(a two-input NAND); logic depth = Yosys ltp -noff (cells between registers, inputs, outputs); "
              "path delay = logical effort (g h + p, h = 4) of the cells of that path, in FO4; one cycle at 1 GHz "
              "with FO4 = 360 ps x drawn gate length in um, 5 FO4 for flip-flops, skew and wires")
NODES_NM = {"28nm": 28, "45nm": 45}
FO4_PS_PER_UM = 360.0
OVERHEAD_FO4 = 5.0
H = 4.0
TAU_PER_FO4 = 5.0
# Logical effort g and parasitic delay p of a gate (Sutherland, Sproull and Harris 1999).
LE = {"INV": (1.0, 1.0), "NAND2": (4 / 3, 2.0), "NOR2": (5 / 3, 2.0), "XOR2": (4.0, 4.0), "MUX2": (2.0, 4.0),
      "AOI21": (2.0, 3.0), "AOI22": (2.0, 4.0)}


def stage_tau(gate, h):
    g, p = LE[gate]
    return g * h + p


def two_stage_tau(gate, h):
    """A gate and an inverter after it driving h: the stage effort g h split evenly over the two."""
    g, p = LE[gate]
    f = (g * h) ** 0.5
    return 2 * f + p + 1.0


# Delay of each generic cell, in tau, driving four of its kind.
CELL_TAU = {
    "$_NOT_": stage_tau("INV", H), "$_BUF_": two_stage_tau("INV", H),
    "$_NAND_": stage_tau("NAND2", H), "$_NOR_": stage_tau("NOR2", H),
    "$_AND_": two_stage_tau("NAND2", H), "$_OR_": two_stage_tau("NOR2", H),
    "$_ANDNOT_": stage_tau("NOR2", H), "$_ORNOT_": stage_tau("NAND2", H),
    "$_XOR_": stage_tau("XOR2", H), "$_XNOR_": stage_tau("XOR2", H),
    "$_MUX_": stage_tau("MUX2", H), "$_NMUX_": stage_tau("MUX2", H),
    "$_AOI3_": stage_tau("AOI21", H), "$_OAI3_": stage_tau("AOI21", H),
    "$_AOI4_": stage_tau("AOI22", H), "$_OAI4_": stage_tau("AOI22", H),
}


def flop_transistors(cell):
    """Transistors of a Yosys flip-flop or latch cell, None for other cells.

    Types: $_DFF_P_ (plain), $_DFF_PP0_ (asynchronous reset), $_DFFE_PP_ and
    $_DFFE_PP0P_ (enable), $_SDFF_PP0_ (synchronous reset), $_SDFFE_PP0P_ and
    $_SDFFCE_PP0P_ (synchronous reset and enable), $_DFFSR_*, $_ALDFF_*,
    $_DLATCH_*."""
    m = re.fullmatch(r"\$_([A-Z]+)_([NP01]+)_", cell)
    if not m:
        return None
    kind, pol = m.group(1), m.group(2)
    if kind.startswith("DLATCH"):
        return 12
    if kind not in ("DFF", "DFFE", "SDFF", "SDFFE", "SDFFCE", "DFFSR", "DFFSRE", "ALDFF", "ALDFFE"):
        return None
    t = 24
    if kind.endswith("E"):
        t += 12
    if kind.startswith("SDFF"):
        t += 6
    elif kind.startswith("DFFSR") or kind.startswith("ALDFF") or \
            (kind == "DFF" and len(pol) == 3) or (kind == "DFFE" and len(pol) == 4):
        t += 4
    return t


def cell_transistors(cell):
    if cell in TRANSISTORS:
        return TRANSISTORS[cell]
    f = flop_transistors(cell)
    if f is None:
        raise SystemExit(f"synth_json: no transistor count for cell type {cell}")
    return f


def is_flop(cell):
    return flop_transistors(cell) is not None


def is_top(name, top):
    """Whether a Yosys module name is the top's (chparam can rename it $paramod$...\\top)."""
    return name == top or name.endswith("\\" + top)


def parse_log(path, top):
    text = open(path).read()
    ver = re.search(r"^(Yosys \S+ \(git sha1 [0-9a-f]+[^)]*\))", text, re.M)
    # The last statistics block of the top module.
    blocks = list(re.finditer(r"^=== (\S+) ===\n(.*?)(?=^===|\Z|^\d+\. )", text, re.M | re.S))
    stat = None
    for b in blocks:
        if is_top(b.group(1), top):
            stat = b.group(2)
    if stat is None:
        raise SystemExit(f"synth_json: no statistics of {top} in {path}")
    cells = {}
    for m in re.finditer(r"^\s+(\$\S+)\s+(\d+)\s*$", stat, re.M):
        cells[m.group(1)] = int(m.group(2))
    total = re.search(r"Number of cells:\s+(\d+)", stat)
    lt = re.search(r"Longest topological path in \S+ \(length=(\d+)\):\n((?:\s+\d+: .*\n)*)", text)
    if not lt:
        raise SystemExit(f"synth_json: no ltp result in {path}")
    lines = [l for l in lt.group(2).splitlines() if l.strip()]
    nodes = [re.sub(r"^\s+\d+: ", "", l).split(" (via")[0].strip() for l in lines]
    vias = [re.search(r"\(via (.*)\)\s*$", l).group(1) if "(via" in l else None for l in lines]
    public = [n[1:].replace(" [", "[") for n in nodes if n.startswith("\\")]
    return {
        "yosys": ver.group(1) if ver else "unknown",
        "cells": dict(sorted(cells.items())),
        "cell_count": int(total.group(1)) if total else sum(cells.values()),
        "logic_depth": int(lt.group(1)),
        "path_nodes": nodes,
        "path_public": public,
        "path_vias": vias,
    }


def path_fo4(vias, netlist, top):
    """The longest path's delay in FO4: its cells' delays by logical effort."""
    mods = [m for name, m in netlist["modules"].items() if is_top(name, top)]
    if len(mods) != 1:
        raise SystemExit(f"synth_json: the netlist holds {len(mods)} modules named {top}")
    cells = mods[0]["cells"]
    tau = 0.0
    for v in vias:
        if v is None:
            continue
        c = cells.get(v) or cells.get("\\" + v)
        if c is None:
            raise SystemExit(f"synth_json: ltp names cell {v}, which the netlist does not hold")
        t = c["type"]
        if t not in CELL_TAU:
            if is_flop(t):
                continue  # ltp -noff starts and ends at flip-flops
            raise SystemExit(f"synth_json: no delay for cell type {t}")
        tau += CELL_TAU[t]
    return tau / TAU_PER_FO4


def timing(fo4_path):
    """Whether a path of `fo4_path` FO4 fits one cycle at 1 GHz at each node (module docstring)."""
    out = {}
    for node, nm in NODES_NM.items():
        fo4_ps = FO4_PS_PER_UM * nm / 1000.0
        budget = 1000.0 / fo4_ps - OVERHEAD_FO4
        out[node] = {"fo4_ps": round(fo4_ps, 2), "fo4_per_cycle": round(budget, 1),
                     "path_ps": round(fo4_path * fo4_ps, 1), "fits_one_cycle": fo4_path <= budget}
    return out


def block_json(a):
    r = parse_log(a.log, a.top)
    with open(a.netlist) as f:
        fo4 = path_fo4(r["path_vias"], json.load(f), a.top)
    params = dict(kv.split("=") for kv in a.params.split(",")) if a.params else {}
    params = {k: int(v) for k, v in params.items()}
    trans = sum(n * cell_transistors(c) for c, n in r["cells"].items())
    flops = sum(n for c, n in r["cells"].items() if is_flop(c))
    pub = r["path_public"]
    j = {
        "block": a.block,
        "width": a.width,
        "width_free": bool(a.width_free),
        "trail_bits": params.get("TW", None),
        "key_bits": params.get("KW", None),
        "top": a.top,
        "params": params,
        "cells": r["cells"],
        "cell_count": r["cell_count"],
        "flip_flops": flops,
        "transistors": trans,
        "gate_equivalents": round(trans / 4.0, 1),
        "logic_depth": r["logic_depth"],
        "longest_path": {
            "levels": r["logic_depth"],
            "from": r["path_nodes"][0] if r["path_nodes"] else "",
            "to": r["path_nodes"][-1] if r["path_nodes"] else "",
            "through": pub,
            "what": " -> ".join(pub) if pub else "",
            "fo4": round(fo4, 1),
        },
        "one_cycle_at_1ghz": timing(fo4),
        "convention": CONVENTION,
        "yosys": r["yosys"],
        "script": a.script,
    }
    with open(a.out + ".tmp", "w") as f:
        json.dump(j, f, indent=1)
        f.write("\n")
    os.replace(a.out + ".tmp", a.out)


def summary(folder):
    """DIR/summary/summary.json and .md over DIR and DIR/more (a folder of
    their own: `trailsim replay --synth DIR` reads every DIR/*.json)."""
    rows = []
    for sub in ("", "more"):
        d = os.path.join(folder, sub)
        if not os.path.isdir(d):
            continue
        for name in sorted(os.listdir(d)):
            if name.endswith(".json") and not name.endswith(".netlist.json") and not name.startswith("summary"):
                r = json.load(open(os.path.join(d, name)))
                r["folder"] = sub or "."
                rows.append(r)
    rows.sort(key=lambda r: (r["folder"], r["block"], r["width"]))
    s = {"rows": [{k: r[k] for k in ("folder", "block", "width", "trail_bits", "key_bits", "cell_count", "flip_flops",
                                     "transistors", "gate_equivalents", "logic_depth")} |
                  {"longest_path": r["longest_path"]["what"], "path_fo4": r["longest_path"]["fo4"],
                   "one_cycle_at_1ghz": r["one_cycle_at_1ghz"]}
                  for r in rows],
         "convention": CONVENTION}
    sdir = os.path.join(folder, "summary")
    os.makedirs(sdir, exist_ok=True)
    with open(os.path.join(sdir, "summary.json.tmp"), "w") as f:
        json.dump(s, f, indent=1)
        f.write("\n")
    os.replace(os.path.join(sdir, "summary.json.tmp"), os.path.join(sdir, "summary.json"))
    lines = ["| folder | block | width | cells | flip-flops | GE | transistors | depth | path FO4 | 1 GHz, 28 nm | 1 GHz, 45 nm | longest path |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|---|---|---|"]
    for r in rows:
        t = r["one_cycle_at_1ghz"]
        fit = lambda n: f"{'yes' if t[n]['fits_one_cycle'] else 'no'} ({t[n]['path_ps']:.0f} ps)"
        lines.append(f"| {r['folder']} | {r['block']} | {r['width']}{' (any)' if r.get('width_free') else ''} | {r['cell_count']} | {r['flip_flops']} | {r['gate_equivalents']:.0f} | "
                     f"{r['transistors']} | {r['logic_depth']} | {r['longest_path']['fo4']} | {fit('28nm')} | {fit('45nm')} | "
                     f"{r['longest_path']['what']} |")
    lines.append("")
    lines.append("Conventions: " + CONVENTION + " (scripts/synth_json.py). In brackets: the path's delay at that "
                 "node; it fits when it is at most 1 ns less 5 FO4.")
    with open(os.path.join(sdir, "summary.md.tmp"), "w") as f:
        f.write("\n".join(lines) + "\n")
    os.replace(os.path.join(sdir, "summary.md.tmp"), os.path.join(sdir, "summary.md"))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--log")
    ap.add_argument("--block")
    ap.add_argument("--width", type=int)
    ap.add_argument("--top")
    ap.add_argument("--params", default="")
    ap.add_argument("--script", default="")
    ap.add_argument("--out")
    ap.add_argument("--netlist", help="the design as Yosys write_json wrote it (for the path's cell types)")
    ap.add_argument("--width_free", type=int, default=0,
                    help="1: the block does not depend on the trail width (written at every width)")
    ap.add_argument("--summary", help="folder of block JSONs: write summary/summary.json and summary/summary.md there")
    a = ap.parse_args()
    if a.summary:
        summary(a.summary)
    elif a.log and a.block and a.width is not None and a.top and a.out and a.netlist:
        block_json(a)
    else:
        ap.error("give --summary DIR, or --log, --netlist, --block, --width, --top and --out")


if __name__ == "__main__":
    sys.exit(main())
