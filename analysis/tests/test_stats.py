import pytest

from trailsim_analysis import stats as S

FULL = "hash[uncle,grand_uncle,postponed]"


def test_config_names_follow_trailsim():
    assert S.config_key("stack") == "stack"
    assert S.config_key("hash", "postponed,uncle,grand_uncle") == FULL
    assert S.config_key("hash", None) == "hash[none]"
    assert S.config_label(FULL) == "hash"


def test_dataset_from_index(dataset):
    kinds = sorted({e.kind for e in dataset.entries})
    assert kinds == ["check", "info", "regs", "replay"]
    assert set(dataset.scenes()) == {"default"}
    checks = dataset.check_results()
    # The --method all file unfolds into its five results.
    assert len([c for c in checks if c["ray_type"] == "primary"]) == 5
    assert len(checks) == 7


def test_dataset_without_index_classifies_by_keys(run_dir):
    (run_dir / "index.json").unlink()
    ds = S.load_dataset(run_dir)
    assert len(ds.of_kind("replay")) == 10
    hashes = [r for r in ds.replay_results() if r["model"] == "cycle" and r["method"] == "hash"]
    # The trace header's block mask (7) becomes trailsim's block names.
    assert sorted(r["config"] for r in hashes) == sorted(["hash[none]", FULL, FULL])


def test_method_rows_merge_check_and_cycle_replay(dataset):
    rows = {(r["ray_type"], r["config"]): r for r in S.method_rows(dataset)}
    r = rows[("primary", FULL)]
    assert r["cycles_per_ray"] == 160.0
    assert r["host_rays_per_second"] == 1250000.0
    assert r["stats_from"] == "replay:cycle"
    assert rows[("shadow", "stack")]["cycles_per_ray"] == 100.0


def test_lookups_avoided():
    av = S.lookups_avoided({"hash": 20, "postponed": 50, "uncle": 20, "grand_uncle": 10})
    assert av["avoided_fraction"] == pytest.approx(0.8)
    assert S.lookups_avoided(None) is None
    assert S.lookups_avoided({"hash": 0})["avoided_fraction"] is None


def test_relative_speed_ratios(dataset):
    rel = {(r["ray_type"], r["config"]): r for r in S.relative_speed_rows(S.method_rows(dataset))}
    # cycles: stack cycles/ray / method cycles/ray; host: method rays/s / stack rays/s.
    assert rel[("primary", "restart")]["cycles_speedup"] == pytest.approx(200 / 250)
    assert rel[("primary", "parent")]["cycles_speedup"] == pytest.approx(200 / 300)
    assert rel[("primary", FULL)]["cycles_speedup"] == pytest.approx(200 / 160)
    assert rel[("primary", "hash[none]")]["cycles_speedup"] == pytest.approx(200 / 180)
    assert rel[("primary", "restart")]["host_speedup"] == pytest.approx(0.8)
    assert rel[("primary", "parent")]["host_speedup"] == pytest.approx(0.5)
    assert rel[("primary", FULL)]["host_speedup"] == pytest.approx(1.25)
    assert rel[("shadow", FULL)]["cycles_speedup"] == pytest.approx(2.0)
    assert rel[("shadow", FULL)]["host_speedup"] == pytest.approx(2.0)
    assert ("primary", "stack") not in rel


def test_relative_speed_missing_numbers_are_none():
    rows = [{"scene": "s", "ray_type": "primary", "config": "stack", "label": "stack", "cycles_per_ray": None,
             "host_rays_per_second": 10.0},
            {"scene": "s", "ray_type": "primary", "config": "parent", "label": "parent", "cycles_per_ray": 5.0,
             "host_rays_per_second": 0.0}]
    (r,) = S.relative_speed_rows(rows)
    assert r["cycles_speedup"] is None
    assert r["host_speedup"] == 0.0


def test_speed_accuracy_rows(dataset):
    rows = S.speed_accuracy_rows(dataset)
    by = {(r["model"], r["config"]): r for r in rows if r["ray_type"] == "primary"}
    assert by[("cycle", "stack")]["rel_error"] == 0.0
    assert by[("sampled", "stack")]["rel_error"] == pytest.approx(0.05)
    assert by[("sampled", FULL)]["rel_error"] == pytest.approx(0.05)
    assert by[("sampled", "stack")]["rays_per_second"] == pytest.approx(1e5)
    assert by[("sampled", "stack")]["error_bound"] == pytest.approx(0.08)
    assert by[("functional", "stack")]["rel_error"] is None
