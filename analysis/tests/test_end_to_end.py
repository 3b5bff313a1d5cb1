"""The main job on the real trailsim binary at a tiny resolution."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
BUILD = Path(os.environ.get("TRAILSIM_BUILD_DIR") or "build")
TRAILSIM = BUILD / "bin" / "trailsim" if BUILD.is_absolute() else REPO / BUILD / "bin" / "trailsim"
RAYS = ("primary", "shadow", "diffuse")
CHANNELS = ("cycles", "nodes", "hash_lookups")

needs_trailsim = pytest.mark.skipif(not TRAILSIM.is_file(), reason=f"{TRAILSIM} not built (./scripts/build.sh)")


def trailsim_has_heatmap() -> bool:
    p = subprocess.run([str(TRAILSIM), "replay", "--help"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                       text=True, timeout=60)
    return "--heatmap" in p.stdout


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """One main job at 32x24 for the tests of this module: (folder, stdout)."""
    out = tmp_path_factory.mktemp("e2e") / "report"
    p = subprocess.run([sys.executable, "-m", "trailsim_analysis", "main-job", "--width", "32", "--height", "24",
                        "--out", str(out), "--trailsim", str(TRAILSIM)],
                       cwd=REPO, env={**os.environ, "PYTHONPATH": str(REPO / "analysis")},
                       stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=600)
    assert p.returncode == 0, p.stdout[-4000:]
    return out, p.stdout


@pytest.mark.e2e
@needs_trailsim
def test_main_job_tiny(tiny_run):
    out, stdout = tiny_run
    assert (out / "report.html").is_file()
    assert f"report: {out / 'report.html'}" in stdout
    index = json.loads((out / "index.json").read_text())
    assert index["failures"] == []
    kinds = [f["kind"] for f in index["files"]]
    assert kinds.count("check") == 15 and kinds.count("capture") == 15
    presets = index["settings"].get("presets", [])
    assert kinds.count("replay") == 15 * (len(index["settings"]["models"]) + len(presets))
    html = (out / "report.html").read_text()
    assert "Every result matches Embree" in html
    # The equal-cost section: the default unit and each preset, per method.
    assert presets == ["unit", "gpu-titanx"]
    assert "<h2>Equal cost</h2>" in html and "preset unit" in html and "preset gpu-titanx" in html
    rep = json.loads((out / "replay" / "cycle-gpu-titanx" / "primary-hash-uncle-grand_uncle-postponed.json").read_text())
    # 99 registers a thread for hash (the build's ptxas report): 512 threads an SM.
    assert rep["preset"] == "gpu-titanx" and rep["slots"]["count"] == 512


@pytest.mark.e2e
@needs_trailsim
def test_main_job_heatmaps(tiny_run):
    if not trailsim_has_heatmap():
        pytest.skip(f"{TRAILSIM} predates `replay --heatmap` (rebuild it)")
    import numpy as np

    from trailsim_analysis import heatmap as H
    out, _ = tiny_run
    index = json.loads((out / "index.json").read_text())
    heat = [f for f in index["files"] if f["kind"] == "heatmap"]
    assert sorted(f["ray_type"] for f in heat) == sorted(RAYS)
    html = (out / "report.html").read_text()
    sec = html[html.index("<h2>Heat maps</h2>"):html.index("<h2>Raw JSON</h2>")]
    for f in heat:
        ray = f["ray_type"]
        assert f["path"] == f"replay/heatmaps/{ray}-hash.exr.f32.json"  # the sidecar: what the report reads
        assert f["model"] == "cycle" and f["config"] == "hash[uncle,grand_uncle,postponed]"
        exr = out / f["exr"]
        assert exr.name == f"{ray}-hash.exr" and exr.read_bytes()[:4] == b"\x76\x2f\x31\x01"  # OpenEXR magic
        assert (out / f["data"]).stat().st_size == 4 * 32 * 24 * 3
        chans, meta = H.read_raw(out / f["path"])
        assert (meta["width"], meta["height"], tuple(meta["channels"])) == (32, 24, CHANNELS)
        replay = json.loads((out / f["replay"]).read_text())
        assert np.sum(chans["nodes"]) == replay["traversal"]["node_visits"]
        assert np.sum(chans["hash_lookups"]) == replay["lookups"]["hash"]
        assert f'<a href="{f["exr"]}">{exr.name}</a>' in sec
        for ch in CHANNELS:
            assert f'<img alt="{ray} rays, hash, cycle model: {ch}" src="data:image/png;base64,' in sec, (ray, ch)
            assert (out / "charts" / "heatmaps" / f"{ray}-hash.exr.f32.{ch}.png").is_file()
    assert sec.count("<img ") == 9 and "✗" not in sec  # every channel sums to the replay's total
