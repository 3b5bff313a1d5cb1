#!/usr/bin/env python3
"""Turns a Yosys log of scripts/synth.sh into the block's JSON, and the
block JSONs of a folder into summary.json and summary.md (README.md,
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
- one cycle at 1 GHz: FO4 delay = 360 ps x drawn gate length in um
  (Hrishikesh et al., "The Optimal Logic Depth per Pipeline Stage is 6 to 8
  FO4 Inverter Delays", ISCA 2002), taken at 2 FO4 per generic cell (XOR and
  MUX levels are slower than one FO4), with 10 FO4 set aside for the
  flip-flops, clock skew and wires.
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
              "(a two-input NAND); logic depth = Yosys ltp -noff (cells between registers, inputs, outputs)")
NODES_NM = {"28nm": 28, "45nm": 45}
FO4_PS_PER_UM = 360.0
FO4_PER_LEVEL = 2.0
OVERHEAD_FO4 = 10.0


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


def parse_log(path, top):
    text = open(path).read()
    ver = re.search(r"^(Yosys \S+ \(git sha1 [0-9a-f]+[^)]*\))", text, re.M)
    # The last statistics block of the top module.
    blocks = list(re.finditer(r"^=== (\S+) ===\n(.*?)(?=^===|\Z|^\d+\. )", text, re.M | re.S))
    stat = None
    for b in blocks:
        if b.group(1) == top:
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
    nodes = [re.sub(r"^\s+\d+: ", "", l).split(" (via")[0].strip() for l in lt.group(2).splitlines() if l.strip()]
    public = [n[1:].replace(" [", "[") for n in nodes if n.startswith("\\")]
    return {
        "yosys": ver.group(1) if ver else "unknown",
        "cells": dict(sorted(cells.items())),
        "cell_count": int(total.group(1)) if total else sum(cells.values()),
        "logic_depth": int(lt.group(1)),
        "path_nodes": nodes,
        "path_public": public,
    }


def timing(depth):
    """Whether `depth` levels fit one cycle at 1 GHz at each node (module docstring)."""
    out = {}
    for node, nm in NODES_NM.items():
        fo4 = FO4_PS_PER_UM * nm / 1000.0
        levels = int((1000.0 / fo4 - OVERHEAD_FO4) / FO4_PER_LEVEL)
        out[node] = {"fo4_ps": round(fo4, 2), "levels_per_cycle": levels, "fits_one_cycle": depth <= levels}
    return out


def block_json(a):
    r = parse_log(a.log, a.top)
    params = dict(kv.split("=") for kv in a.params.split(",")) if a.params else {}
    params = {k: int(v) for k, v in params.items()}
    trans = sum(n * cell_transistors(c) for c, n in r["cells"].items())
    flops = sum(n for c, n in r["cells"].items() if is_flop(c))
    pub = r["path_public"]
    j = {
        "block": a.block,
        "width": a.width,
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
        },
        "one_cycle_at_1ghz": timing(r["logic_depth"]),
        "convention": CONVENTION,
        "yosys": r["yosys"],
        "script": a.script,
    }
    with open(a.out + ".tmp", "w") as f:
        json.dump(j, f, indent=1)
        f.write("\n")
    os.replace(a.out + ".tmp", a.out)


def summary(folder):
    rows = []
    for name in sorted(os.listdir(folder)):
        if name.endswith(".json") and name != "summary.json":
            rows.append(json.load(open(os.path.join(folder, name))))
    rows.sort(key=lambda r: (r["block"], r["width"]))
    s = {"rows": [{k: r[k] for k in ("block", "width", "trail_bits", "key_bits", "cell_count", "flip_flops",
                                     "transistors", "gate_equivalents", "logic_depth")} |
                  {"longest_path": r["longest_path"]["what"], "one_cycle_at_1ghz": r["one_cycle_at_1ghz"]}
                  for r in rows],
         "convention": CONVENTION}
    with open(os.path.join(folder, "summary.json.tmp"), "w") as f:
        json.dump(s, f, indent=1)
        f.write("\n")
    os.replace(os.path.join(folder, "summary.json.tmp"), os.path.join(folder, "summary.json"))
    lines = ["| block | width | cells | flip-flops | GE | transistors | depth | 1 GHz, 28 nm | 1 GHz, 45 nm | longest path |",
             "|---|---:|---:|---:|---:|---:|---:|---|---|---|"]
    for r in rows:
        t = r["one_cycle_at_1ghz"]
        fit = lambda n: f"{'yes' if t[n]['fits_one_cycle'] else 'no'} ({t[n]['levels_per_cycle']})"
        lines.append(f"| {r['block']} | {r['width']} | {r['cell_count']} | {r['flip_flops']} | {r['gate_equivalents']:.0f} | "
                     f"{r['transistors']} | {r['logic_depth']} | {fit('28nm')} | {fit('45nm')} | "
                     f"{r['longest_path']['what']} |")
    lines.append("")
    lines.append("Conventions: " + CONVENTION + ". One cycle: the depth against the levels that fit 1 ns "
                 "(FO4 = 360 ps x drawn gate length in um, Hrishikesh et al. ISCA 2002; 2 FO4 a level; 10 FO4 "
                 "for flip-flops, skew and wires), in brackets.")
    with open(os.path.join(folder, "summary.md.tmp"), "w") as f:
        f.write("\n".join(lines) + "\n")
    os.replace(os.path.join(folder, "summary.md.tmp"), os.path.join(folder, "summary.md"))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--log")
    ap.add_argument("--block")
    ap.add_argument("--width", type=int)
    ap.add_argument("--top")
    ap.add_argument("--params", default="")
    ap.add_argument("--script", default="")
    ap.add_argument("--out")
    ap.add_argument("--summary", help="folder of block JSONs: write summary.json and summary.md there")
    a = ap.parse_args()
    if a.summary:
        summary(a.summary)
    elif a.log and a.block and a.width is not None and a.top and a.out:
        block_json(a)
    else:
        ap.error("give --summary DIR, or --log, --block, --width, --top and --out")


if __name__ == "__main__":
    sys.exit(main())
