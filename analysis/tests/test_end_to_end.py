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


@pytest.mark.e2e
@pytest.mark.skipif(not TRAILSIM.is_file(), reason=f"{TRAILSIM} not built (./scripts/build.sh)")
def test_main_job_tiny(tmp_path):
    out = tmp_path / "report"
    p = subprocess.run([sys.executable, "-m", "trailsim_analysis", "main-job", "--width", "32", "--height", "24",
                        "--out", str(out), "--trailsim", str(TRAILSIM)],
                       cwd=REPO, env={**os.environ, "PYTHONPATH": str(REPO / "analysis")},
                       stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=600)
    assert p.returncode == 0, p.stdout[-4000:]
    assert (out / "report.html").is_file()
    assert f"report: {out / 'report.html'}" in p.stdout
    index = json.loads((out / "index.json").read_text())
    assert index["failures"] == []
    kinds = [f["kind"] for f in index["files"]]
    assert kinds.count("check") == 15 and kinds.count("capture") == 15
    assert kinds.count("replay") == 15 * len(index["settings"]["models"])
    html = (out / "report.html").read_text()
    assert "Every result matches Embree" in html
