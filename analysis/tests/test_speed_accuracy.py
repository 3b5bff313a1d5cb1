"""trailsim_analysis speed-accuracy on a stand-in for the trailsim binary (a
script answering `replay ... --json` with fixed numbers), so that what the
script does with the models' answers can be checked exactly."""
import csv
import json
import stat

import pytest

from trailsim_analysis import speed_accuracy as SA

FAKE = r'''#!/usr/bin/env python3
import json, sys
a = sys.argv[1:]
model = a[a.index("--model") + 1]
seed = int(a[a.index("--sample-seed") + 1]) if "--sample-seed" in a else 0
threads = int(a[a.index("--threads") + 1]) if "--threads" in a else 1
threads = threads or 4                                                  # 0: "all cores", four here
cpr = {"cycle": 100.0, "functional": 90.0}.get(model, 100.0 + seed)   # sampled: +seed %
out = {"model": model, "rays": 1000, "cycles_per_ray": cpr, "sim_seconds": 9.0,
       "sim_cpu_seconds": {"cycle": 2.0, "functional": 0.5}.get(model, 0.1),
       "trace": {"scene": "/x/dragon.glb", "ray_type": "diffuse", "method": "hash"}}
if model == "cycle":
    out["sim_seconds"] = 2.5                                            # its wall clock, one thread
if model == "sampled":
    out.update({"error_bound": 0.02 * seed, "rays_detailed": 100, "units": 17, "threads": threads,
                "sim_seconds": 0.1, "wall_seconds": 0.125 / threads})
print(json.dumps(out))
'''


@pytest.fixture
def fake(tmp_path):
    p = tmp_path / "trailsim"
    p.write_text(FAKE)
    p.chmod(p.stat().st_mode | stat.S_IEXEC)
    return str(p)


def test_rows_per_seed_and_summary(fake, tmp_path):
    out = tmp_path / "sa"
    assert SA.main(["t.trace", "--trailsim", fake, "--out", str(out), "--seeds", "2"]) == 0
    rows = json.loads((out / "speed_accuracy.json").read_text())
    # cycle + functional + every sampled setting with 2 seeds, each on 1 thread and on all cores.
    assert len(rows) == 2 + 2 * 2 * len(SA.SAMPLED_SETTINGS)
    s1 = [r for r in rows if r["model"] == "sampled" and r["seed"] == 1]
    assert sorted({r["threads"] for r in s1}) == [1, 4]
    assert all(r["signed_error"] == pytest.approx(0.01) for r in s1)
    # Host time is the CPU time of the model's threads: 2.0 / 0.1, on any count.
    assert all(r["speedup_vs_cycle"] == pytest.approx(20.0) for r in s1)
    # Wall clock: the cycle model's 2.5 s over 0.125 s on one thread, over 0.03125 s on four.
    assert all(r["wall_speedup_vs_cycle"] == pytest.approx(20.0 if r["threads"] == 1 else 80.0) for r in s1)
    with open(out / "speed_accuracy_summary.csv") as f:
        summary = list(csv.DictReader(f))
    pt = next(r for r in summary if r["model"] == "sampled" and r["setting"] == SA.SAMPLED_SETTINGS[0][0])
    assert (pt["scene"], pt["ray_type"], int(pt["n"])) == ("dragon.glb", "diffuse", 2)
    assert float(pt["rel_error"]) == pytest.approx(0.015)      # mean of 1% and 2%
    assert float(pt["max_rel_error"]) == pytest.approx(0.02)
    assert float(pt["error_bound"]) == pytest.approx(0.03)
    assert float(pt["wall_speedup_1_thread"]) == pytest.approx(20.0)
    assert (int(pt["threads_most"]), float(pt["wall_speedup_most_threads"])) == (4, pytest.approx(80.0))
    assert (out / "speed_accuracy.png").stat().st_size > 0
    assert not [p for p in out.iterdir() if p.name.startswith(".")], "no temporary file is left"


def test_seeds_must_be_positive(fake, tmp_path):
    with pytest.raises(SystemExit):
        SA.main(["t.trace", "--trailsim", fake, "--out", str(tmp_path), "--seeds", "0"])


@pytest.mark.parametrize("bad", ["", "1,x", "-1", "2,,0"])
def test_threads_must_be_counts(fake, tmp_path, bad):
    with pytest.raises(SystemExit):
        SA.main(["t.trace", "--trailsim", fake, "--out", str(tmp_path), "--threads", bad])


def test_one_thread_count_only(fake, tmp_path):
    out = tmp_path / "sa"
    assert SA.main(["t.trace", "--trailsim", fake, "--out", str(out), "--seeds", "1", "--threads", "1"]) == 0
    rows = json.loads((out / "speed_accuracy.json").read_text())
    assert len(rows) == 2 + len(SA.SAMPLED_SETTINGS)
    with open(out / "speed_accuracy_summary.csv") as f:
        pt = next(r for r in csv.DictReader(f) if r["model"] == "sampled")
    assert float(pt["wall_speedup_1_thread"]) == pytest.approx(20.0)
    assert int(pt["threads_most"]) == 1


def test_settings_filter(fake, tmp_path):
    out = tmp_path / "sa"
    names = [SA.SAMPLED_SETTINGS[1][0], SA.SAMPLED_SETTINGS[-1][0]]
    assert SA.main(["t.trace", "--trailsim", fake, "--out", str(out), "--seeds", "1", "--threads", "1",
                    "--settings", "; ".join(names)]) == 0
    rows = json.loads((out / "speed_accuracy.json").read_text())
    assert sorted(r["setting"] for r in rows if r["model"] == "sampled") == sorted(names)


def test_unknown_setting_is_refused(fake, tmp_path):
    with pytest.raises(SystemExit):
        SA.main(["t.trace", "--trailsim", fake, "--out", str(tmp_path), "--settings", "units=7"])
