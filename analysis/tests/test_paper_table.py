"""The paper-shaped table (issue 16): views from `trailsim info --json`, the
GPU check's timings read from a gpu_check.json made here, the table's mean
and view rows, its CSV and HTML; with trailsim (marker e2e), a tiny run."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import pytest

from trailsim_analysis import binary
from trailsim_analysis import paper_table as PT


def result(preset, scene, ray, view, method, rps):
    return {"throughput": {"rays_per_second": rps},
            "paper_table": {"preset": preset, "scene": scene, "ray_type": ray, "view": view, "method": method}}


def gpu_check_json(tmp_path: Path) -> Path:
    """A gpu_check.json as cuda/gpu_check.sh writes it (format
    trailsim-gpu-check, version 2): conference timed (parent refused by the
    bench), armadillo's bench failed, dragon skipped by the time budget."""
    def run(rays, method, rps):
        if rps is None:
            return {"method": method, "ray_type": rays, "refused": "made up refusal"}
        return {"method": method, "ray_type": rays, "equal_to_host": True, "rays": 786432,
                "timing": {"launches": 3, "kernel_seconds": 0.01, "rays_per_second": rps,
                           "best_rays_per_second": rps * 1.01, "hits_equal_to_host": True},
                "device": {"name": "NVIDIA TITAN X (made up)", "sm_count": 24, "compute_capability": "5.2"}}
    doc = {"format": "trailsim-gpu-check", "version": 2, "status": "ok", "error": "", "commit": "abc", "seconds": 100,
           "arch": "52", "nvidia_smi": "NVIDIA TITAN X, 5.2, 000.00, 12288 MiB", "regs": None, "tests": [],
           "timing": [{"scene": "conference", "camera": "0,300,0,1000,200,300,0,1,0,60", "width": 1024, "height": 768,
                       "exit": 0, "error": "",
                       "result": {"scene": "/x/conference.glb", "camera": "0,300,0,1000,200,300,0,1,0,60",
                                  "width": 1024, "height": 768, "equal_to_host": True,
                                  "runs": [run("primary", "stack", 400e6), run("primary", "hash", 500e6),
                                           run("primary", "parent", None)]}},
                      {"scene": "armadillo", "camera": "auto", "width": 1024, "height": 768, "exit": 2,
                       "error": "trailsim_cuda_bench: error: made up", "result": None},
                      {"scene": "dragon", "camera": "auto", "width": 1024, "height": 768,
                       "skipped": "time budget of 450s spent"}],
           "trace_files": []}
    p = tmp_path / "gpu_check.json"
    p.write_text(json.dumps(doc))
    return p


def test_views_come_from_info_and_fall_back_to_the_automatic_camera():
    info = {"views": [{"name": "front", "camera": [0] * 10, "inside": False, "source": "s"},
                      {"name": "inside", "camera": [1] * 10, "inside": True, "source": "s"}]}
    v, note = PT.pick_views(info, "all", [])
    assert [x["name"] for x in v] == ["front", "inside"] and v[1]["inside"] and note == ""
    assert [x["camera"] for x in v] == ["front", "inside"]  # passed to trailsim as --camera NAME
    v, note = PT.pick_views({"scene": {}}, "all", [])
    assert [x["name"] for x in v] == ["auto"] and v[0]["camera"] is None and "no named views" in note
    v, _ = PT.pick_views(info, "inside,auto", [("mine", [0, 300, 0, 1000, 200, 300, 0, 1, 0, 60])])
    assert [x["name"] for x in v] == ["inside", "auto", "mine"]
    assert float(v[2]["camera"].split(",")[1]) == 300.0
    with pytest.raises(PT.TableError, match="not one of this scene's views"):
        PT.pick_views(info, "nosuch", [])
    with pytest.raises(PT.TableError, match="10 numbers"):
        PT.parse_camera("1,2,3")


def test_gpu_check_timings_are_read_per_scene_ray_type_and_method(tmp_path):
    gpu, notes = PT.read_gpu_results([str(gpu_check_json(tmp_path)), str(tmp_path / "missing.json")])
    assert set(gpu) == {("conference", "primary", "stack"), ("conference", "primary", "hash")}
    g = gpu[("conference", "primary", "hash")]
    assert g["rays_per_second"] == 500e6 and g["device"] == "NVIDIA TITAN X (made up)" and g["width"] == 1024
    assert g["camera"] == "0,300,0,1000,200,300,0,1,0,60" and g["best_rays_per_second"] == pytest.approx(505e6)
    assert any("parent: no timing (made up refusal)" in n for n in notes)
    assert any("dragon: no timing (time budget" in n for n in notes)
    assert any("armadillo: no timing (trailsim_cuda_bench: error: made up)" in n for n in notes)
    assert any("missing.json: not a gpu_check.json" in n for n in notes)
    old = tmp_path / "old.json"
    old.write_text(json.dumps({"format": "trailsim-gpu-check", "version": 1, "timing": []}))
    assert any("version 1" in n for n in PT.read_gpu_results([str(old)])[1])


def test_table_rows_average_the_views_and_show_each(tmp_path):
    res = [result("unit", "/s/conference.glb", "primary", "a", "stack", 100e6),
           result("unit", "/s/conference.glb", "primary", "a", "hash", 120e6),
           result("unit", "/s/conference.glb", "primary", "a", "parent", 80e6),
           result("unit", "/s/conference.glb", "primary", "b", "stack", 200e6),
           result("unit", "/s/conference.glb", "primary", "b", "hash", 210e6),
           result("unit", "/s/conference.glb", "primary", "b", "parent", 100e6)]
    gpu, _ = PT.read_gpu_results([str(gpu_check_json(tmp_path))])
    rows = PT.build_table(res, ["unit"], ["stack", "parent", "hash"], gpu)
    assert [r["view"] for r in rows] == ["mean", "a", "b"]
    mean, a, b = rows
    assert a["hash_pct"] == pytest.approx(20.0) and b["hash_pct"] == pytest.approx(5.0)
    assert mean["stack_mrays"] == pytest.approx(150.0)
    assert mean["hash_pct"] == pytest.approx(12.5)  # the mean of the views' differences
    assert mean["parent_pct"] == pytest.approx(-35.0)
    assert mean["gpu_stack_mrays"] == pytest.approx(400.0) and mean["gpu_hash_pct"] == pytest.approx(25.0)
    assert mean["gpu_parent_pct"] is None  # its bench failed
    text = PT.ranking_text(rows, "unit", ["stack", "parent", "hash"])
    assert "hash is faster than the stack in 1 of 1" in text and "agrees with the paper on hash" in text
    assert "agrees on parent-link (slower)" in text
    # A method faster than the paper says is called a difference.
    res[2]["throughput"]["rays_per_second"] = 300e6
    rows2 = PT.build_table(res, ["unit"], ["stack", "parent", "hash"], {})
    assert "differs on parent-link" in PT.ranking_text(rows2, "unit", ["stack", "parent", "hash"])
    assert "gpu_stack_mrays" not in rows2[0]

    c, h = PT.write_outputs(tmp_path, rows, [{"name": "unit", "description": "d", "unsourced": ["latencies"]}],
                            ["stack", "parent", "hash"], {"scenes": "conference"}, ["a note"], [])
    got = list(csv.DictReader(io.StringIO(c.read_text())))
    assert [r["view"] for r in got] == ["mean", "a", "b"]
    assert float(got[0]["hash_pct"]) == pytest.approx(12.5) and float(got[0]["gpu_hash_pct"]) == pytest.approx(25.0)
    html = h.read_text()
    assert "Preset unit" in html and "+12.5%" in html and "GPU stack M rays/s (measured)" in html
    assert "NVIDIA TITAN X (made up)" in html and "latencies" in html and "a note" in html


def test_a_missing_view_leaves_the_mean_open():
    res = [result("unit", "x", "primary", "a", "stack", 100e6), result("unit", "x", "primary", "a", "hash", 110e6),
           result("unit", "x", "primary", "b", "stack", 100e6)]
    rows = PT.build_table(res, ["unit"], ["stack", "hash"], {})
    assert rows[0]["view"] == "mean" and rows[0]["hash_pct"] is None and rows[0]["stack_mrays"] == 100.0


TRAILSIM = binary.find_trailsim(None)


@pytest.mark.e2e
@pytest.mark.skipif(not TRAILSIM.is_file(), reason=f"needs a built trailsim at {TRAILSIM}")
def test_a_tiny_table_from_trailsim(tmp_path):
    if not isinstance(binary.trailsim_json(TRAILSIM, "config", "--presets", "--json"), list):
        pytest.skip("this trailsim has no presets")
    out = tmp_path / "t"
    rc = PT.main(["--out", str(out), "--scenes", "default", "--views", "auto", "--width", "8", "--height", "6",
                  "--rays", "primary", "--preset", "unit", "--gpu-results", str(tmp_path / "none" / "*.json")])
    assert rc == 0
    rows = list(csv.DictReader(io.StringIO((out / "paper_table.csv").read_text())))
    assert [(r["preset"], r["scene"], r["view"]) for r in rows] == [("unit", "default", "mean"),
                                                                    ("unit", "default", "auto")]
    assert float(rows[0]["stack_mrays"]) > 0 and rows[0]["hash_pct"] != ""
    assert not list((out / "traces").glob("*.trace"))  # deleted once replayed
    # Run again: nothing left to do, the same table.
    assert PT.main(["--out", str(out), "--scenes", "default", "--views", "auto", "--width", "8", "--height", "6",
                    "--rays", "primary", "--preset", "unit", "--gpu-results", str(tmp_path / "none" / "*.json")]) == 0
    assert list(csv.DictReader(io.StringIO((out / "paper_table.csv").read_text()))) == rows
    assert PT.main(["--out", str(out), "--preset", "nosuch"]) == 2
