"""The sweep report (sweep_report), the readings of the what-ifs (readings),
the combined what-if report (whatifs) and the main report's link to it.

Most tests run without trailsim: the six ready-made sweeps are expanded as
they are, and their point files written with made-up statistics from a
formula, so that the table, charts and reports are the real ones on numbers
the test controls. One test per report also runs on the real binary (e2e)."""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from trailsim_analysis import readings as RD
from trailsim_analysis import report as REP
from trailsim_analysis import sweep as SW
from trailsim_analysis import sweep_output as O
from trailsim_analysis import sweep_report as R
from trailsim_analysis import sweep_tasks as T
from trailsim_analysis import whatifs as W

REPO = Path(__file__).resolve().parents[2]
BUILD = Path(os.environ.get("TRAILSIM_BUILD_DIR") or "build")
TRAILSIM = BUILD / "bin" / "trailsim" if BUILD.is_absolute() else REPO / BUILD / "bin" / "trailsim"
needs_trailsim = pytest.mark.skipif(not TRAILSIM.is_file(), reason=f"{TRAILSIM} not built (./scripts/build.sh)")

BASE = {"stack": 100.0, "restart": 104.0, "parent": 120.0, "hash": 110.0}
#: cycles per ray added per cycle of memory latency above 100, per method
SLOPE = {"stack": 0.50, "restart": 0.52, "parent": 0.66, "hash": 0.55}


def fake_stats(p: dict, tweak: dict | None = None) -> dict:
    """Made-up replay statistics of point p: cycles per ray grow with the
    memory latency and fall with the rays in flight; the hash method's
    lookups fall with each block; the stack's state grows with its on-chip
    entries. `tweak` changes the formula's constants."""
    t = {"slope": SLOPE, "base": BASE, "hash_bits": 128, "sram_factor": 0.8, **(tweak or {})}
    m, cfg = p["method"], p["config"]
    lat = float(cfg.get("memory.latency", 200))
    slots = float(cfg.get("unit.ray_slots", 32))
    if cfg.get("unit.state_budget_bits"):  # equal cost: the slots that fit, at the bits per ray below
        slots = max(1.0, float(cfg["unit.state_budget_bits"]) // (205 if m == "stack" else t["hash_bits"]))
    nblocks = 0 if p["blocks"] == "none" else len(p["blocks"].split(","))
    lookups = 4.0 / (1 + nblocks) if m == "hash" else 0.0
    ray = {"primary": 1.0, "shadow": 0.9, "diffuse": 1.3}[p["ray_type"]]
    cpr = (t["base"][m] + 8 * lookups + t["slope"][m] * (lat - 100)) * ray * max(1.0, 32 / slots) ** 0.8
    if m == "hash" and cfg.get("hash.placement") == "sram":
        cpr -= 8 * lookups * (1 - t["sram_factor"]) * lat / 100
    entries = int(cfg.get("stack.onchip_entries", 8))
    if m == "stack":
        bits = {"node": 25, "stack": 180, "stack_onchip": 18 * entries, "total": 205}
        cpr += 3.0 if entries < 10 else 0.0  # spills
    else:
        bits = {"trail": 32, "key": 32, "node": 64, "total": t["hash_bits"]}
    return {"model": "cycle", "rays": 100, "cycles": cpr * 100, "cycles_per_ray": cpr,
            "lookups": {"hash": lookups * 100}, "state_bits_per_ray": bits,
            "slots": {"count": slots}, "throughput": {"rays_per_second": 1e9 / cpr},
            "stat_units": {"cycles_per_ray": {"unit": "cycles per ray"}}}


def fake_points(name: str, width: int = 8, height: int = 6) -> tuple[SW.Sweep, list[dict]]:
    sw = SW.load_sweep(name)
    SW.apply_overrides(sw, [("width", width), ("height", height)])
    return sw, SW.expand(sw)


def fake_table(name: str, tweak: dict | None = None):
    sw, pts = fake_points(name)
    recs = {p["id"]: {"point": p["id"], "status": "ok", "attempts": 1, "stats": fake_stats(p, tweak)} for p in pts}
    return O.build_table(pts, recs, sw)


def fake_sweep(out: Path, name: str, tweak: dict | None = None, fail: int | None = None, skip: int | None = None):
    """OUT written as sweep.py writes it, from point files with fake_stats:
    point number `fail` failed, point `skip` never ran."""
    sw, pts = fake_points(name)
    SW.write_plan(out, sw, pts)
    for i, p in enumerate(pts):
        if i == skip:
            continue
        rec = {"format": T.POINT_FORMAT, "version": T.POINT_VERSION, "point": p["id"], "attempts": 1,
               "seconds": 0.01, "status": "ok", "error": None, "stats": fake_stats(p, tweak)}
        if i == fail:
            rec.update(status="failed", attempts=2, stats=None,
                       error="exit 2: trailsim: error: memory.latency: value 0 out of range 1..100000")
        T.atomic_write_json(out / "points" / f"{p['id']}.json", rec)
    res = SW.write_outputs(out, sw, pts, {"command": f"python -m trailsim_analysis sweep {name} --fake",
                                         "mode": "made up by the test"}, log=lambda _: None)
    return sw, pts, res


def text_of(html: str) -> str:
    """The page's text (tags, styles and embedded images left out)."""
    html = re.sub(r"<style>.*?</style>", "", html, flags=re.S)
    text = re.sub(r"\s+", " ", re.sub(r"<[^>]+>", " ", html)).replace("&#x27;", "'")
    return re.sub(r" ([:;,.)])", r"\1", text)


# ---------------------------------------------------------------------------
# The sweep report

def test_sweep_report_has_settings_reading_chart_and_every_point(tmp_path):
    out = tmp_path / "memory_latency"
    sw, pts, res = fake_sweep(out, "memory_latency", fail=3, skip=5)
    assert res["report"] == out / "report.html" and res["failed"] == 1 and res["pending"] == 1
    html = (out / "report.html").read_text(encoding="utf-8")
    text = text_of(html)
    assert "What-if: memory_latency" in html and sw.description in text
    assert "python -m trailsim_analysis sweep memory_latency --fake" in text
    assert "8x6" in text and "cycle" in text and "default" in text
    # The chart, embedded, and a link to it.
    assert html.count('src="data:image/png;base64,') == 1 and 'href="charts/memory_latency.png"' in html
    # Every point, with a link to its file.
    for p in pts:
        assert f'href="points/{p["id"]}.json"' in html, p["id"]
    assert len(re.findall(r'href="points/[0-9a-f]+\.json"', html)) == len(pts) + 1  # + the failed point's row
    # The failed point with its error; the one not run said so.
    assert "1 of 32 point(s) failed" in text and "value 0 out of range" in text
    assert "1 of 32 point(s) not run yet" in text
    # The reading of this sweep, from its numbers: the failed point was the
    # stack's at 800, so restart is fastest there.
    reading = RD.reading("memory_latency", O.read_table(out))
    assert reading in text and "1 failed and 1 not-run point(s) of 32 are left out" in reading
    assert "Primary rays: the fastest method changes with the latency: stack at 100, 200 and 400; restart at 800" \
        in reading
    assert not list(out.glob(".report.html.*"))  # written through a temporary name, nothing left behind


def test_sweep_report_is_written_again_from_the_folder(tmp_path):
    out = tmp_path / "s"
    fake_sweep(out, "stack_entries")
    (out / "report.html").unlink()
    p = subprocess.run([sys.executable, "-m", "trailsim_analysis", "sweep-report", str(out)], cwd=REPO,
                       env={**os.environ, "PYTHONPATH": str(REPO / "analysis")}, stdout=subprocess.PIPE,
                       stderr=subprocess.PIPE, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    assert "What-if: stack_entries" in (out / "report.html").read_text(encoding="utf-8")
    with pytest.raises(R.SweepFolderError, match="no sweep here"):
        R.write_sweep_report(tmp_path / "nothing")


# ---------------------------------------------------------------------------
# The readings follow the numbers

def test_memory_latency_reading_follows_the_numbers():
    base = RD.reading("memory_latency", fake_table("memory_latency"))
    assert "Primary rays: stack is fastest at every memory latency from 100 to 800 cycles" in base
    assert "parent suffers most from slow memory" in base
    # Make hash gain less per cycle of latency than everyone: it overtakes the stack at high latency.
    flat = dict(SLOPE, hash=0.40)
    other = RD.reading("memory_latency", fake_table("memory_latency", {"slope": flat}))
    assert other != base
    assert "the fastest method changes with the latency: stack at 100 and 200; hash at 400 and 800" in other
    assert "stack is fastest at every" not in other


def test_stack_entries_reading_finds_where_the_stack_overtakes_the_hash_state():
    t = RD.reading("stack_entries", fake_table("stack_entries"))
    # stack: 25 + 18 x entries bits; hash 128: between 4 (97) and 8 (169), at 5.7.
    assert "overtakes the hash method's 128 bits between 4 entries (97 bits) and 8 (169 bits)" in t
    assert "about 5.7 entries" in t
    t2 = RD.reading("stack_entries", fake_table("stack_entries", {"hash_bits": 400}))
    assert "between 16 entries (313 bits) and 32 (601 bits)" in t2 and "about 20.8 entries" in t2
    assert t2 != t
    t3 = RD.reading("stack_entries", fake_table("stack_entries", {"hash_bits": 50}))
    assert "above the hash method's 50 bits already at 4 entries" in t3


def test_building_blocks_hash_placement_and_rays_in_flight_readings_follow_the_numbers():
    bb = RD.reading("building_blocks", fake_table("building_blocks"))
    assert "hash lookups per ray fall from 4.00 (none) to 0.80 (+tmask), 80% fewer" in bb
    assert "the largest step is postponed" in bb and "the stack stays faster" in bb
    fast = RD.reading("building_blocks", fake_table("building_blocks", {"base": dict(BASE, hash=60.0)}))
    assert "faster than the stack" in fast and "the stack stays faster" not in fast

    hp = RD.reading("hash_placement", fake_table("hash_placement"))
    hp2 = RD.reading("hash_placement", fake_table("hash_placement", {"sram_factor": 0.5}))
    assert "the hash tables on chip (sram) instead of in memory cut cycles/ray by" in hp
    assert "alone recovers" in hp and hp2 != hp

    rf = RD.reading("rays_in_flight", fake_table("rays_in_flight"))
    assert "from 1 to 64 rays in flight, cycles/ray fall" in rf and "from 32 slots on" in rf
    rf2 = RD.reading("rays_in_flight", fake_table("rays_in_flight", {"base": dict(BASE, stack=130.0)}))
    assert rf2 != rf and "The fastest at every count is restart" in rf2


def test_reading_says_what_is_missing():
    df = fake_table("memory_latency")
    df.loc[df.index[:4], "status"] = "failed"
    t = RD.reading("memory_latency", df)
    assert "(4 failed and 0 not-run point(s) of 32 are left out" in t
    df["status"] = "pending"
    assert "nothing to read" in RD.reading("memory_latency", df)
    # A sweep without a reader of its own gets the generic one.
    sw, _ = fake_points("memory_latency")
    g = RD.reading("my_sweep", fake_table("memory_latency"), sw.charts)
    assert g.startswith("primary: lowest cycles_per_ray at memory.latency 100 stack")


# ---------------------------------------------------------------------------
# The combined report

def test_ready_made_what_ifs_are_the_sweep_files():
    assert sorted(W.WHATIFS) == sorted(p.stem for p in SW.SWEEPS_DIR.glob("*.yaml"))


def test_combined_report_names_all_six_with_chart_and_reading(tmp_path):
    for name in W.WHATIFS:
        fake_sweep(tmp_path / name, name, fail=0 if name == "rays_in_flight" else None)
    page = W.write_combined(tmp_path, [{"name": n, "seconds": 1.5} for n in W.WHATIFS],
                            {"command": "python -m trailsim_analysis whatifs --fake"})
    html = page.read_text(encoding="utf-8")
    text = text_of(html)
    assert page == tmp_path / "whatifs.html"
    for name in W.WHATIFS:
        assert f'<h2 id="{name}">{name}</h2>' in html and f'href="{name}/report.html"' in html
    assert html.count('src="data:image/png;base64,') == 7  # equal_cost draws two charts
    summary = json.loads((tmp_path / "whatifs.json").read_text())
    assert [w["name"] for w in summary["whatifs"]] == list(W.WHATIFS)
    for w in summary["whatifs"]:
        assert w["reading"] and w["reading"] in text, w["name"]
    assert "rays_in_flight: some points failed (1 failed point(s))" in text
    assert "overtakes the hash method's 128 bits" in text and "What-ifs: default at 8x6" in text


def test_combined_report_without_a_sweep_folder_says_so(tmp_path):
    fake_sweep(tmp_path / "memory_latency", "memory_latency")
    W.write_combined(tmp_path, [{"name": "memory_latency"}, {"name": "stack_entries", "rc": 2,
                                                           "error": "scene file 'x.glb' not found"}])
    text = text_of((tmp_path / "whatifs.html").read_text(encoding="utf-8"))
    assert "stack_entries: could not run" in text and "scene file 'x.glb' not found" in text


def test_report_only_writes_the_combined_report_again_and_keeps_the_run_settings(tmp_path):
    fake_sweep(tmp_path / "stack_entries", "stack_entries")
    W.write_combined(tmp_path, [{"name": "stack_entries", "rc": 0, "seconds": 12.5}],
                     {"command": "python -m trailsim_analysis whatifs --the-run", "elapsed_seconds": 99.0})
    (tmp_path / "whatifs.html").unlink()
    assert W.main(["--only", "stack_entries", "--out", str(tmp_path), "--report-only"]) == 0
    summary = json.loads((tmp_path / "whatifs.json").read_text())
    assert summary["settings"]["command"] == "python -m trailsim_analysis whatifs --the-run"
    assert summary["settings"]["elapsed_seconds"] == 99.0 and "--report-only" in summary["settings"]["report_rewritten"]
    assert summary["whatifs"][0]["seconds"] == 12.5 and (tmp_path / "whatifs.html").is_file()


def test_share_traces_links_a_trace_another_what_if_captured(tmp_path):
    _, pts = fake_points("stack_entries")
    rel = pts[0]["trace"]
    src = tmp_path / "memory_latency" / rel
    src.parent.mkdir(parents=True)
    src.write_bytes(b"trace")
    T.atomic_write_json(src.with_suffix(".json"), {"ok": True, "key": pts[0]["trace_key"]})
    dest = tmp_path / "stack_entries"
    assert W.share_traces(tmp_path, pts, dest) == 1
    assert (dest / rel).read_bytes() == b"trace"
    assert T.read_json((dest / rel).with_suffix(".json"))["copied_from"] == str(src)
    assert W.share_traces(tmp_path, pts, dest) == 0  # there already


# ---------------------------------------------------------------------------
# The main report's link

def test_main_report_links_the_what_if_report_only_when_asked(run_dir, tmp_path):
    wi = tmp_path / "wi"
    fake_sweep(wi / "stack_entries", "stack_entries")
    W.write_combined(wi, [{"name": "stack_entries"}])
    html = REP.write_report(run_dir, whatifs=wi).read_text(encoding="utf-8")
    assert "<h2>What-ifs</h2>" in html and 'href="../wi/whatifs.html"' in html
    assert 'href="../wi/whatifs.html#stack_entries"' in html and "overtakes the hash method" in text_of(html)
    # Without the option (and none in the index) there is no such section
    # (test_report.py writes that report); a folder without one is noted.
    assert "No what-if report in" in REP.whatifs_section(run_dir, tmp_path / "none")


def test_main_job_takes_the_whatifs_option():
    from trailsim_analysis import main_job
    a = main_job.parse_args(["--whatifs", "/tmp/x"])
    assert a.whatifs == "/tmp/x"
    assert main_job.parse_args([]).whatifs is None


# ---------------------------------------------------------------------------
# On the real binary

def run_module(*args, timeout=120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "trailsim_analysis", *map(str, args), "--trailsim", str(TRAILSIM)],
                          cwd=REPO, env={**os.environ, "PYTHONPATH": str(REPO / "analysis")},
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, timeout=timeout)


@pytest.mark.e2e
@needs_trailsim
def test_small_sweep_writes_its_report(tmp_path):
    f = tmp_path / "small.yaml"
    f.write_text("""
name: small
description: two methods, two latencies
fixed: {scene: default, width: 8, height: 6, blocks: "uncle,grand_uncle,postponed"}
axes:
  method: [stack, hash]
  memory.latency: [100, 400]
chart: {x: memory.latency, y: cycles_per_ray, series: method}
""", encoding="utf-8")
    out = tmp_path / "out"
    p = run_module("sweep", f, "--serial", "--out", out)
    assert p.returncode == 0, p.stderr[-3000:]
    assert f"report: {out / 'report.html'}" in p.stdout
    html = (out / "report.html").read_text(encoding="utf-8")
    assert "What-if: small" in html and "two methods, two latencies" in html
    assert 'src="data:image/png;base64,' in html and 'href="charts/small.png"' in html
    df = O.read_table(out)
    assert len(df) == 4
    for pid in df["point"]:
        assert f'href="points/{pid}.json"' in html
    assert "All 4 points ok." in html and "sweep small.yaml --serial" in html.replace(str(tmp_path) + "/", "")


@pytest.mark.e2e
@needs_trailsim
def test_whatifs_command_runs_the_sweeps_and_writes_the_combined_report(tmp_path):
    out = tmp_path / "wi"
    p = run_module("whatifs", "--only", "hash_placement,stack_entries", "--width", 8, "--height", 6, "--serial",
                   "--out", out)
    assert p.returncode == 0, p.stderr[-3000:]
    assert "trace(s) linked from the other what-ifs" in p.stderr  # the hash traces of hash_placement
    html = (out / "whatifs.html").read_text(encoding="utf-8")
    for name in ("hash_placement", "stack_entries"):
        assert (out / name / "report.html").is_file() and f'<h2 id="{name}">' in html
    assert "overtakes the hash method" in text_of(html) or "hash method's" in text_of(html)
    assert json.loads((out / "whatifs.json").read_text())["settings"]["traces_linked"] >= 1
