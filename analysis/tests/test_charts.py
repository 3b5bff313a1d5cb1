from pathlib import Path

import pytest

from trailsim_analysis import charts as C
from trailsim_analysis import stats as S

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def is_png(p: Path) -> bool:
    return p.is_file() and p.read_bytes()[:8] == PNG_MAGIC and p.stat().st_size > 1000


@pytest.fixture
def rows(dataset):
    return S.method_rows(dataset)


def test_lookups_chart(rows, tmp_path):
    assert is_png(C.lookups_chart(rows, tmp_path / "l.png"))


def test_backtrack_chart(rows, tmp_path):
    assert is_png(C.backtrack_chart(rows, tmp_path / "b.png"))


def test_state_bits_chart_with_and_without_regs(rows, dataset, tmp_path):
    assert is_png(C.state_bits_chart(rows, dataset.scenes(), tmp_path / "s.png"))
    assert is_png(C.state_bits_chart(rows, dataset.scenes(), tmp_path / "r.png", regs=dataset.regs()))


def test_cycles_chart(rows, tmp_path):
    assert is_png(C.cycles_chart(rows, tmp_path / "c.png"))


def test_relative_speed_chart(rows, tmp_path):
    assert is_png(C.relative_speed_chart(S.relative_speed_rows(rows), tmp_path / "r.png"))


def test_speed_accuracy_chart_from_table(tmp_path):
    table = [
        {"scene": "default", "ray_type": "primary", "model": "cycle", "setting": "default",
         "rays_per_second": 1e4, "rel_error": 0.0},
        {"scene": "default", "ray_type": "primary", "model": "sampled", "setting": "1/16",
         "rays_per_second": 2e5, "rel_error": 0.04, "error_bound": 0.06},
        {"scene": "default", "ray_type": "shadow", "model": "sampled", "setting": "1/16",
         "rays_per_second": 3e5, "rel_error": 0.02},
        {"scene": "default", "ray_type": "primary", "model": "functional", "setting": "default",
         "rays_per_second": 1e6, "rel_error": None},
    ]
    table.append({"scene": "default", "ray_type": "primary", "model": "sampled", "setting": "1/16",
                  "rays_per_second": 4e5, "rel_error": 0.01, "error_bound": 0.02})  # a second seed
    assert is_png(C.speed_accuracy_chart(table, tmp_path / "sa.png"))
    pts = {(p["ray_type"], p["model"], p["setting"]): p for p in C.speed_accuracy_points(table)}
    # One point per scene and ray type: the two primary runs together, the shadow run apart.
    assert pts[("primary", "sampled", "1/16")]["n"] == 2
    assert pts[("primary", "sampled", "1/16")]["rel_error"] == pytest.approx(0.025)
    assert pts[("primary", "sampled", "1/16")]["max_rel_error"] == pytest.approx(0.04)
    assert pts[("primary", "sampled", "1/16")]["rays_per_second"] == pytest.approx(3e5)
    assert pts[("primary", "sampled", "1/16")]["error_bound"] == pytest.approx(0.04)
    assert pts[("shadow", "sampled", "1/16")]["rel_error"] == pytest.approx(0.02)
    assert pts[("primary", "functional", "default")]["rel_error"] is None


def test_charts_without_data_say_not_available(tmp_path):
    for fn, args in ((C.lookups_chart, ([],)), (C.backtrack_chart, ([],)), (C.cycles_chart, ([],)),
                     (C.relative_speed_chart, ([],)), (C.speed_accuracy_chart, ([],))):
        assert is_png(fn(*args, tmp_path / f"{fn.__name__}.png"))
    assert is_png(C.state_bits_chart([], {}, tmp_path / "sb.png", regs={}))


def test_rows_with_missing_keys_do_not_crash(tmp_path):
    rows = [{"scene": "s", "ray_type": "primary", "config": "stack", "label": "stack", "method": "stack",
             "rays": None, "cycles_per_ray": None, "lookups": None, "backtracks": None, "state_bits": None}]
    assert is_png(C.backtrack_chart(rows, tmp_path / "b.png"))
    assert is_png(C.cycles_chart(rows, tmp_path / "c.png"))
    assert is_png(C.state_bits_chart(rows, {}, tmp_path / "s.png"))


def test_draw_all(dataset, tmp_path):
    out = C.draw_all(dataset, tmp_path / "charts")
    assert set(out) == {"cycles_per_ray", "lookups", "backtracks", "state_bits", "relative_speed", "speed_accuracy"}
    assert all(is_png(p) for p in out.values())
