"""Parameter sweeps (trailsim_analysis.sweep): the sweep file and its points
without trailsim; then, on the real binary at 16x12, a two-worker Dask
LocalCluster against --serial, a sweep stopped half way and started again,
and points that fail while the others go on."""

import json
import os
import signal
import stat
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from trailsim_analysis import sweep as SW
from trailsim_analysis import sweep_output as O

REPO = Path(__file__).resolve().parents[2]
BUILD = Path(os.environ.get("TRAILSIM_BUILD_DIR") or "build")
TRAILSIM = BUILD / "bin" / "trailsim" if BUILD.is_absolute() else REPO / BUILD / "bin" / "trailsim"
needs_trailsim = pytest.mark.skipif(not TRAILSIM.is_file(), reason=f"{TRAILSIM} not built (./scripts/build.sh)")

SMALL = """
name: small
fixed: {scene: default, width: 16, height: 12, seed: 1, model: cycle, blocks: "uncle,grand_uncle,postponed"}
axes:
  method: [stack, hash]
  memory.latency: [100, 400]
chart: {x: memory.latency, y: cycles_per_ray, series: method}
"""


def write(tmp_path: Path, text: str, name: str = "sweep.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


# ---------------------------------------------------------------------------
# Without trailsim

def test_parse_and_expand(tmp_path):
    sw = SW.load_sweep(write(tmp_path, SMALL))
    assert sw.name == "small" and [a.key for a in sw.axes] == ["method", "memory.latency"]
    pts = SW.expand(sw)
    assert len(pts) == 4
    assert [(p["method"], p["config"]["memory.latency"]) for p in pts] == [
        ("stack", 100), ("stack", 400), ("hash", 100), ("hash", 400)]
    # One trace per method, shared by both latencies; ids differ per point and are stable.
    assert len({p["trace_key"] for p in pts}) == 2 and len({p["id"] for p in pts}) == 4
    assert [p["id"] for p in SW.expand(SW.load_sweep(write(tmp_path, SMALL)))] == [p["id"] for p in pts]
    assert pts[0]["blocks"] == "none" and pts[2]["blocks"] == "uncle,grand_uncle,postponed"


def test_blocks_axis_collapses_for_methods_without_blocks(tmp_path):
    sw = SW.parse_sweep({"axes": {"rays": ["primary"], "method": ["stack", "hash"],
                                  "blocks": {"none": "none", "+uncle": "uncle"}}}, "bb")
    pts = SW.expand(sw)
    assert [(p["method"], p["blocks"]) for p in pts] == [("stack", "none"), ("hash", "none"), ("hash", "uncle")]
    assert pts[0]["ignored"] == ["blocks"] and pts[0]["labels"] == {}
    assert pts[2]["labels"] == {"blocks": "+uncle"} and pts[2]["ray_type"] == "primary"


def test_overrides(tmp_path):
    sw = SW.parse_sweep({"fixed": {"width": 16}, "axes": {"scene": ["tetra", "grid"], "unit.ray_slots": [1, 2]}}, "o")
    SW.apply_overrides(sw, [("scene", "hairball"), ("width", 8), SW.parse_set("unit.ray_slots=[4, 8, 16]")])
    assert sw.fixed["scene"] == "hairball" and sw.fixed["width"] == 8 and sw.axis("scene") is None
    assert sw.axis("unit.ray_slots").values == [4, 8, 16]
    assert {p["scene"] for p in SW.expand(sw)} == {"hairball"}


@pytest.mark.parametrize("data, words", [
    ({"axes": {"latency": [1]}}, "unknown sweep key"),
    ({"axes": {"capture.width": [8]}}, "sets --width itself"),
    ({"fixed": {"memory.latency": [1, 2]}}, "goes under axes"),
    ({"axez": {}}, "unknown top-level key"),
    ({"fixed": {"method": "bvh"}}, "method 'bvh'"),
    ({"fixed": {"scene": "no/such.glb"}}, "not found"),
    ({"chart": {"x": "a"}}, "needs at least x and y"),
])
def test_bad_sweep_files_are_refused(data, words):
    with pytest.raises(SW.SweepError, match=words):
        SW.expand(SW.parse_sweep(data, "bad"))


def test_unknown_config_key_is_refused_with_a_suggestion():
    pts = SW.expand(SW.parse_sweep({"axes": {"memory.latencyy": [1]}}, "t"))
    with pytest.raises(SW.SweepError, match="did you mean 'memory.latency'"):
        SW.check_config_keys(pts, {"memory": {"latency": 200}})


def test_ready_made_sweeps_parse_and_have_a_chart():
    names = sorted(p.stem for p in SW.SWEEPS_DIR.glob("*.yaml"))
    assert names == ["building_blocks", "equal_cost", "hash_placement", "memory_latency", "rays_in_flight",
                     "stack_entries"]
    for n in names:
        sw = SW.load_sweep(n)
        assert sw.charts, n
        assert sw.fixed.get("scene", "default") == "default"
        assert SW.expand(sw), n


def test_table_flattens_and_marks_pending(tmp_path):
    sw = SW.load_sweep(write(tmp_path, SMALL))
    pts = SW.expand(sw)
    stats = {"cycles_per_ray": 12.5, "rays": 4, "model": "cycle", "lookups": {"hash": 3}, "trace": {"file": "x"},
             "config": {"memory": {"latency": 100, "max_outstanding": 64}}, "stat_units": {"rays": {"unit": "rays"}},
             "state_bits_per_ray": {"total": 169, "stack": 144, "stack_onchip": 72}, "list": [1, 2]}
    recs = {pts[0]["id"]: {"point": pts[0]["id"], "status": "ok", "attempts": 1, "stats": stats},
            pts[1]["id"]: {"point": pts[1]["id"], "status": "failed", "attempts": 2, "error": "exit 2: bad"}}
    df = O.build_table(pts, recs, sw)
    assert list(df["status"]) == ["ok", "failed", "pending", "pending"]
    r = df.iloc[0]
    assert r["cycles_per_ray"] == 12.5 and r["lookups.hash"] == 3 and r["config.memory.max_outstanding"] == 64
    assert r["state_bits_onchip"] == 169 - 144 + 72
    assert "trace.file" not in df.columns and "list" not in df.columns and "stat_units.rays.unit" not in df.columns
    assert df.iloc[1]["error"] == "exit 2: bad" and list(df["config.memory.latency"]) == [100, 400, 100, 400]
    O.write_table(df, tmp_path)
    assert len(pd.read_parquet(tmp_path / "table.parquet")) == 4 and len(pd.read_csv(tmp_path / "table.csv")) == 4


# ---------------------------------------------------------------------------
# On the real binary

def counting_wrapper(tmp_path: Path) -> tuple[Path, Path]:
    """A trailsim that logs each command line into a file, then runs the real one."""
    log = tmp_path / "commands.log"
    w = tmp_path / "trailsim-counting"
    w.write_text(f'#!/bin/sh\nprintf "%s\\n" "$*" >> "{log}"\nexec "{TRAILSIM}" "$@"\n', encoding="utf-8")
    w.chmod(w.stat().st_mode | stat.S_IXUSR)
    return w, log


def commands(log: Path, sub: str) -> list[str]:
    if not log.is_file():
        return []
    return [ln for ln in log.read_text().splitlines() if ln.startswith(sub + " ") and "--help" not in ln]


def run_sweep(*args, trailsim=TRAILSIM, timeout=110) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "trailsim_analysis", "sweep", *map(str, args),
                           "--trailsim", str(trailsim)],
                          cwd=REPO, env={**os.environ, "PYTHONPATH": str(REPO / "analysis")},
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, timeout=timeout)


def points(out: Path) -> dict[str, dict]:
    return {p.stem: json.loads(p.read_text()) for p in (out / "points").glob("*.json")}


@pytest.mark.e2e
@needs_trailsim
def test_dask_two_workers_gives_the_serial_table(tmp_path):
    f = write(tmp_path, SMALL)
    serial = run_sweep(f, "--serial", "--out", tmp_path / "serial")
    assert serial.returncode == 0, serial.stderr[-3000:]
    dask = run_sweep(f, "--workers", 2, "--out", tmp_path / "dask")
    assert dask.returncode == 0, dask.stderr[-3000:]
    assert "local Dask cluster, 2 worker(s)" in dask.stderr and "2 Dask worker(s) ready" in dask.stderr
    assert "4/4 points done, 0 failed" in dask.stderr
    a, b = O.comparable(O.read_table(tmp_path / "serial")), O.comparable(O.read_table(tmp_path / "dask"))
    assert len(a) == 4 and (a["status"] == "ok").all()
    assert a["cycles_per_ray"].notna().all() and "config.memory.latency" in a.columns
    pd.testing.assert_frame_equal(a, b)
    ca = O.comparable(O.read_table(tmp_path / "serial", "csv"))
    cb = O.comparable(O.read_table(tmp_path / "dask", "csv"))
    pd.testing.assert_frame_equal(ca, cb)
    # Latency costs cycles, for both methods.
    for m in ("stack", "hash"):
        r = a[a["method"] == m].set_index("config.memory.latency")["cycles_per_ray"]
        assert r[400] > r[100]
    for d in ("serial", "dask"):
        assert (tmp_path / d / "charts" / "small.png").stat().st_size > 0
        assert len(list((tmp_path / d / "traces").glob("*.trace"))) == 2


@pytest.mark.e2e
@needs_trailsim
def test_stopped_sweep_resumes_without_running_a_point_twice(tmp_path):
    f = write(tmp_path, SMALL)
    wrapper, log = counting_wrapper(tmp_path)
    out = tmp_path / "out"
    first = run_sweep(f, "--serial", "--max-points", 2, "--out", out, trailsim=wrapper)
    assert first.returncode == SW.EXIT_INCOMPLETE, first.stderr[-3000:]
    assert len(points(out)) == 2 and len(commands(log, "replay")) == 2
    assert list(O.read_table(out)["status"]) == ["ok", "ok", "pending", "pending"]
    assert "2 of 4 point(s) not run yet" in (out / "report.html").read_text(encoding="utf-8")
    # The rest on a Dask cluster: the same point files, the done ones skipped.
    second = run_sweep(f, "--workers", 2, "--out", out, trailsim=wrapper)
    assert second.returncode == 0, second.stderr[-3000:]
    assert "(2 done before, 2 to run)" in second.stderr
    replays = commands(log, "replay")
    assert len(replays) == 4 and len(set(replays)) == 4, replays  # each point replayed exactly once
    assert len(commands(log, "capture")) == 2  # each trace captured once
    recs = points(out)
    assert len(recs) == 4 and all(r["status"] == "ok" and r["attempts"] == 1 for r in recs.values())
    assert len({r["run_id"] for r in recs.values()}) == 2
    # The report was written again by the resumed run: every point, all ok.
    html = (out / "report.html").read_text(encoding="utf-8")
    assert "All 4 points ok." in html and "not run yet" not in html
    assert all(f'href="points/{pid}.json"' in html for pid in recs)
    # A third run has nothing to do.
    third = run_sweep(f, "--serial", "--out", out, trailsim=wrapper)
    assert third.returncode == 0 and len(commands(log, "replay")) == 4
    assert "4 done before, 0 to run" in third.stderr
    assert (O.read_table(out)["status"] == "ok").all()


@pytest.mark.e2e
@needs_trailsim
def test_failing_point_is_recorded_and_the_others_go_on(tmp_path):
    # memory.latency 0 is out of range: trailsim replay refuses it.
    f = write(tmp_path, """
fixed: {scene: default, width: 16, height: 12, method: hash}
axes:
  memory.latency: [0, 200, 300]
chart: {x: memory.latency, y: cycles_per_ray}
""")
    wrapper, log = counting_wrapper(tmp_path)
    out = tmp_path / "out"
    p = run_sweep(f, "--workers", 2, "--out", out, trailsim=wrapper)
    assert p.returncode == SW.EXIT_POINTS_FAILED, p.stderr[-3000:]
    df = O.read_table(out).set_index("config.memory.latency")
    assert list(df["status"]) == ["failed", "ok", "ok"]
    assert "out of range" in df.loc[0, "error"] and df.loc[0, "attempts"] == 2  # retried once
    assert df.loc[[200, 300], "cycles_per_ray"].notna().all() and pd.isna(df.loc[0, "cycles_per_ray"])
    assert "FAILED: memory.latency=0" in p.stderr
    rec = points(out)[df.loc[0, "point"]]
    assert rec["status"] == "failed" and "out of range" in rec["error"]
    html = (out / "report.html").read_text(encoding="utf-8")
    failed = html[html.index("<h2>Failed points</h2>"):]
    assert "1 of 3 point(s) failed" in html and "memory.latency=0" in failed and "out of range" in failed
    assert len(commands(log, "replay")) == 2 + 2
    # Started again, the failed point counts as done unless --retry-failed.
    again = run_sweep(f, "--serial", "--out", out, trailsim=wrapper)
    assert again.returncode == SW.EXIT_POINTS_FAILED and len(commands(log, "replay")) == 4
    retry = run_sweep(f, "--serial", "--retry-failed", "--out", out, trailsim=wrapper)
    assert retry.returncode == SW.EXIT_POINTS_FAILED and len(commands(log, "replay")) == 6


@pytest.mark.e2e
@needs_trailsim
def test_failing_capture_fails_its_points_only(tmp_path):
    f = write(tmp_path, """
fixed: {width: 16, height: 12, method: stack}
axes:
  scene: [default, "deep:levels=0"]
  memory.latency: [100, 200]
""")
    out = tmp_path / "out"
    p = run_sweep(f, "--serial", "--out", out)
    assert p.returncode == SW.EXIT_POINTS_FAILED, p.stderr[-3000:]
    df = O.read_table(out)
    assert list(df["status"]) == ["ok", "ok", "failed", "failed"]
    assert df["error"].iloc[2].startswith("capture of traces/deep-")


def test_run_stoppable_turns_errors_and_sigterm_into_exit_codes(capsys):
    # sweep and whatifs share this: a SweepError is one line and exit 2; Ctrl-C
    # and SIGTERM (a batch system's stop) are exit 130 with the message.
    def bad():
        raise SW.SweepError("no such scene 'x.glb'")

    assert SW.run_stoppable("whatifs", bad, "stopped") == SW.EXIT_ERROR
    assert capsys.readouterr().err == "whatifs: no such scene 'x.glb'\n"

    def terminated():
        os.kill(os.getpid(), signal.SIGTERM)
        raise AssertionError("SIGTERM did not stop the body")

    before = signal.getsignal(signal.SIGTERM)
    assert SW.run_stoppable("sweep", terminated, "stopped; run it again to go on") == 130
    assert capsys.readouterr().err == "sweep: stopped; run it again to go on\n"
    assert signal.getsignal(signal.SIGTERM) is before  # the handler is put back
    assert SW.run_stoppable("sweep", lambda: 0, "stopped") == 0
