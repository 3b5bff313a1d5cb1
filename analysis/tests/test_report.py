import re

from conftest import FIXTURES

import pytest

from trailsim_analysis import report


@pytest.fixture(scope="module")
def html(tmp_path_factory):
    """The report of fixtures/run, written once for the tests that only read it."""
    import shutil
    d = tmp_path_factory.mktemp("report") / "run"
    shutil.copytree(FIXTURES / "run", d)
    return report.write_report(d).read_text(encoding="utf-8")


def test_report_has_headline_numbers_first(html):
    head = html[: html.index("<h2>Charts</h2>")]
    for text in ("default", "1,234", "0.420", "Every result matches Embree"):
        assert text in head, text
    # depth 18 in its card, the cycles per ray of every method, the lookups avoided.
    assert re.search(r"BVH depth</div><div class=\"v\">18<", head)
    for cpr in ("200", "250", "300", "180", "160"):
        assert f"<td class=\"\">{cpr}</td>" in head, cpr
    assert "80.0%" in head and "75.0%" in head
    assert "<b>227</b>" in head and "<b>123</b>" in head


def test_report_is_self_contained(html):
    assert html.count("data:image/png;base64,") >= 6
    assert not re.search(r"<(script|link)\b", html)
    assert not re.search(r"src=\"(?!data:)", html)
    assert "replay/cycle/primary-hash.json" in html  # raw JSON linked and embedded
    assert "&quot;cycles_per_ray&quot;: 160.0" in html


def test_report_relative_speed_table(html):
    assert "1.25×" in html and "0.80×" in html and "0.67×" in html and "2.00×" in html


def test_report_shows_mismatches(tmp_path):
    import shutil
    d = tmp_path / "m"
    shutil.copytree(FIXTURES / "mismatch", d)
    html = report.write_report(d).read_text(encoding="utf-8")  # no index: classified by keys
    assert "3 mismatches against Embree" in html
    assert "ray 7: t 1.5 but Embree 1.25" in html


def test_report_shows_failed_steps(run_dir):
    import json
    idx = json.loads((run_dir / "index.json").read_text())
    idx["failures"] = [{"step": "replay cycle diffuse stack", "command": "trailsim replay x.trace --model cycle",
                        "rc": 2, "message": "trailsim: error: boom"}]
    (run_dir / "index.json").write_text(json.dumps(idx))
    html = report.write_report(run_dir).read_text(encoding="utf-8")
    assert "1 step(s) failed" in html and "trailsim replay x.trace --model cycle" in html
    assert "<h2>What-ifs</h2>" not in html  # only with --whatifs (or settings.whatifs in the index)


def add_heatmap(run_dir, ray="primary"):
    """A synthetic heat map in the main job's layout, listed in the index as
    the main job lists it (path: the sidecar; exr, data, replay beside it)."""
    import json

    import numpy as np

    from trailsim_analysis import heatmap as H
    d = run_dir / "replay" / "heatmaps"
    d.mkdir(parents=True, exist_ok=True)
    h, w = 10, 10
    cycles = np.logspace(1, 4, h * w).reshape(h, w)       # 3 orders of magnitude: log scale
    nodes = np.full((h, w), 7.0)
    lookups = np.zeros((h, w))
    lookups[2, :] = 2                                      # 20 = lookups.hash of the fixture's replay
    H.write_raw(d / f"{ray}-hash.exr.f32", {"cycles": cycles, "nodes": nodes, "hash_lookups": lookups},
                data=f"{ray}-hash.exr.f32", exr=f"{ray}-hash.exr", model="cycle")
    (d / f"{ray}-hash.exr").write_bytes(b"v/1\x01 not a real EXR")
    idx = json.loads((run_dir / "index.json").read_text())
    idx["files"].append({"kind": "heatmap", "path": f"replay/heatmaps/{ray}-hash.exr.f32.json",
                         "exr": f"replay/heatmaps/{ray}-hash.exr", "data": f"replay/heatmaps/{ray}-hash.exr.f32",
                         "replay": "replay/cycle/primary-hash.json", "scene": "default", "ray_type": ray,
                         "method": "hash", "blocks": "uncle,grand_uncle,postponed",
                         "config": "hash[uncle,grand_uncle,postponed]", "model": "cycle"})
    (run_dir / "index.json").write_text(json.dumps(idx))


def heat_section(html):
    return html[html.index("<h2>Heat maps</h2>"):html.index("<h2>Raw JSON</h2>")]


def test_report_heatmap_previews_per_channel(run_dir):
    add_heatmap(run_dir)
    sec = heat_section(report.write_report(run_dir).read_text(encoding="utf-8"))
    assert "No heat maps" not in sec
    for ch in ("cycles", "nodes", "hash_lookups"):
        assert f'<img alt="primary rays, hash, cycle model: {ch}" src="data:image/png;base64,' in sec, ch
        assert (run_dir / "charts" / "heatmaps" / f"primary-hash.exr.f32.{ch}.png").is_file()
        assert f"<code>{ch}</code>" in sec  # in the table of what each channel means
    assert sec.count("<img ") == 3
    assert '<a href="replay/heatmaps/primary-hash.exr">primary-hash.exr</a>' in sec
    assert "(log scale)" in sec and "(linear scale)" in sec  # cycles log, the others linear
    assert "20 ✓" in sec  # hash lookups summed over the pixels = lookups.hash of the replay


def test_report_heatmap_problems_are_shown_not_raised(run_dir):
    import json
    add_heatmap(run_dir)
    (run_dir / "replay" / "heatmaps" / "primary-hash.exr.f32").write_bytes(b"\0" * 12)  # too short
    (run_dir / "replay" / "heatmaps" / "primary-hash.exr").unlink()
    sec = heat_section(report.write_report(run_dir).read_text(encoding="utf-8"))
    assert "need 1200" in sec and "primary-hash.exr <span class=\"na\">(missing)</span>" in sec
    idx = json.loads((run_dir / "index.json").read_text())
    idx["files"] = [f for f in idx["files"] if f["kind"] != "heatmap"]
    idx["settings"]["heatmaps"] = "not asked for (--no-heatmaps)"
    (run_dir / "index.json").write_text(json.dumps(idx))
    sec = heat_section(report.write_report(run_dir).read_text(encoding="utf-8"))
    assert "No heat maps in this run (not asked for (--no-heatmaps))." in sec
