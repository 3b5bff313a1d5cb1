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
