import json

import pytest

from trailsim_analysis import binary as B
from trailsim_analysis import main_job as M

FULL = "hash[uncle,grand_uncle,postponed]"

HELP_CLI11 = """Replay a trace in a model of the traversal unit and print its statistics
Usage: trailsim replay [OPTIONS] file

Positionals:
  file TEXT:FILE REQUIRED     trace file (trailsim capture)

Options:
  -h,--help                   Print this help message and exit
  --model TEXT:{cycle,functional,sampled} [cycle]
                              model to run: cycle: cycle-level model; functional: events only; sampled: a sample
  --config TEXT:FILE          unit configuration, JSON
"""


@pytest.fixture
def steps(tmp_path):
    return M.plan("/opt/ts/trailsim", "default", 32, 24, ["cycle", "sampled"], tmp_path, threads=1)


def by_id(steps):
    return {s.id: s for s in steps}


def test_parse_models_from_cli11_choices():
    assert B.parse_models(HELP_CLI11) == ["cycle", "functional", "sampled"]


def test_parse_models_from_description_only():
    text = "  --model TEXT [cycle]  model to run: cycle: cycle-level model; functional: fast\n"
    assert B.parse_models(text) == ["cycle", "functional"]
    assert B.parse_models("no such option here") == []


def test_plan_counts(steps):
    # info + regs, then per ray type (3) and configuration (5): check, capture,
    # trace-info and one replay per model (2).
    assert len(steps) == 2 + 3 * 5 * (3 + 2)
    kinds = [s.kind for s in steps]
    assert kinds.count("check") == 15 and kinds.count("capture") == 15 and kinds.count("replay") == 30
    assert {s.meta.get("ray_type") for s in steps if s.kind == "check"} == {"primary", "shadow", "diffuse"}
    assert {s.meta["config"] for s in steps if s.kind == "capture"} == {"stack", "restart", "parent", FULL,
                                                                          "hash[none]"}


def test_plan_commands(steps, tmp_path):
    s = by_id(steps)
    assert s["info"].argv == ["/opt/ts/trailsim", "info", "default", "--json", "--build-threads", "1"]
    assert s["regs"].optional
    cap = s["capture shadow hash[none]"]
    assert cap.argv[:8] == ["/opt/ts/trailsim", "capture", "default", "--rays", "shadow", "--method", "hash",
                            "--blocks"]
    assert cap.argv[8] == "none"
    i = cap.argv.index("-o")
    assert cap.argv[i + 1] == str(tmp_path / "traces" / "shadow-hash-none.trace")
    assert cap.argv[cap.argv.index("--width") + 1] == "32"
    assert cap.argv[cap.argv.index("--height") + 1] == "24"
    assert "--json" in cap.argv
    full = s[f"check primary {FULL}"]
    assert full.argv[full.argv.index("--blocks") + 1] == "uncle,grand_uncle,postponed"
    assert full.ok_codes == (0, 1)  # 1: mismatches, JSON still printed
    stack = s["check diffuse stack"]
    assert "--blocks" not in stack.argv and stack.argv[stack.argv.index("--method") + 1] == "stack"
    rep = s["replay sampled diffuse parent"]
    assert rep.argv == ["/opt/ts/trailsim", "replay", str(tmp_path / "traces" / "diffuse-parent.trace"),
                        "--model", "sampled", "--json", "--quiet"]
    assert rep.deps == ["capture diffuse parent"]
    assert rep.out == "replay/sampled/diffuse-parent.json"
    assert s["trace-info primary restart"].deps == ["capture primary restart"]
    assert s["capture primary restart"].deps == ["info"] and s["check shadow stack"].deps == ["info"]
    outs = [x.out for x in steps]
    assert len(outs) == len(set(outs))


def test_plan_without_regs_and_custom_ray_types(tmp_path):
    steps = M.plan("ts", "bunny.glb", 8, 8, ["cycle"], tmp_path, ray_types=("primary",), with_regs=False)
    assert [s.kind for s in steps].count("regs") == 0
    assert len(steps) == 1 + 5 * 4


class FakeRunner:
    """Stands in for run_step: fails the steps named, succeeds the rest."""

    def __init__(self, fail=()):
        self.fail, self.ran = set(fail), []

    def __call__(self, step, out_dir, timeout):
        self.ran.append(step.id)
        if step.id in self.fail:
            return M.Outcome(step, "failed", 0.1, 2, "trailsim: error: boom")
        return M.Outcome(step, "ok", 0.1, 0)


def test_failed_info_skips_everything(steps, tmp_path):
    run = FakeRunner(fail={"info"})
    outcomes = M.execute(steps, tmp_path, 2, M.Progress(len(steps)), runner=run)
    assert run.ran == ["info"]
    assert all(o.status == "skipped" for k, o in outcomes.items() if k != "info")


def test_execute_runs_deps_first_and_skips_after_failure(steps, tmp_path, capsys):
    run = FakeRunner(fail={"capture primary stack"})
    outcomes = M.execute(steps, tmp_path, 2, M.Progress(len(steps)), runner=run)
    assert len(outcomes) == len(steps)
    assert outcomes["capture primary stack"].status == "failed"
    for dep in ("replay cycle primary stack", "replay sampled primary stack", "trace-info primary stack"):
        assert outcomes[dep].status == "skipped"
        assert dep not in run.ran
    assert outcomes["replay cycle primary restart"].status == "ok"
    assert run.ran.index("capture shadow parent") < run.ran.index("replay cycle shadow parent")
    out = capsys.readouterr().out
    assert "command failed (exit 2): /opt/ts/trailsim capture default --rays primary --method stack" in out
    assert f"{len(steps)}/{len(steps)}" in out


def test_run_step_saves_json_and_reports_failures(tmp_path):
    ok = M.Step("x", "info", ["python3", "-c", "print('{\"a\": 1}')"], "sub/x.json")
    assert M.run_step(ok, tmp_path, 30).status == "ok"
    assert json.loads((tmp_path / "sub" / "x.json").read_text()) == {"a": 1}
    bad = M.Step("y", "info", ["python3", "-c", "import sys; sys.stderr.write('no scene'); sys.exit(2)"], "y.json")
    o = M.run_step(bad, tmp_path, 30)
    assert o.status == "failed" and o.rc == 2 and "no scene" in o.message
    mism = M.Step("z", "check", ["python3", "-c", "print('{\"mismatches\": 3}'); raise SystemExit(1)"], "z.json",
                  ok_codes=(0, 1))
    assert M.run_step(mism, tmp_path, 30).status == "ok"
    opt = M.Step("r", "regs", ["python3", "-c", "raise SystemExit(2)"], "r.json", optional=True)
    assert M.run_step(opt, tmp_path, 30).status == "unavailable"
    text = M.Step("t", "info", ["python3", "-c", "print('not json')"], "t.json")
    assert "not JSON" in M.run_step(text, tmp_path, 30).message


def test_main_without_binary_fails_clearly(tmp_path, capsys):
    rc = M.main(["--trailsim", str(tmp_path / "nope"), "--out", str(tmp_path / "o")])
    assert rc == M.EXIT_FAILED
    assert "no trailsim binary" in capsys.readouterr().err


def test_slug():
    assert M.slug(FULL) == "hash-uncle-grand_uncle-postponed"
    assert M.slug("hash[none]") == "hash-none"


def test_plan_heatmaps_on_the_cycle_replay_of_hash_only(steps, tmp_path):
    heat = [s for s in steps if "--heatmap" in s.argv]
    assert sorted(s.id for s in heat) == sorted(f"replay cycle {r} {FULL}" for r in ("primary", "shadow", "diffuse"))
    for s in heat:
        ray = s.meta["ray_type"]
        assert s.argv[s.argv.index("--heatmap") + 1] == str(tmp_path / "replay" / "heatmaps" / f"{ray}-hash.exr")
        assert s.out == f"replay/cycle/{ray}-hash-uncle-grand_uncle-postponed.json"  # its JSON as before
        assert s.products == [{"kind": "heatmap", "path": f"replay/heatmaps/{ray}-hash.exr.f32.json",
                               "exr": f"replay/heatmaps/{ray}-hash.exr",
                               "data": f"replay/heatmaps/{ray}-hash.exr.f32", "replay": s.out}]
    # No extra step: the replay that was there writes the heat map too.
    assert len(steps) == 2 + 3 * 5 * (3 + 2)
    assert all(not s.products for s in steps if s not in heat)
    off = M.plan("ts", "default", 8, 8, ["cycle"], tmp_path, heatmaps=False)
    assert not any("--heatmap" in s.argv or s.products for s in off)
    sampled_only = M.plan("ts", "default", 8, 8, ["sampled"], tmp_path)
    assert not any("--heatmap" in s.argv for s in sampled_only)  # sampled refuses --heatmap


def test_supports_heatmap():
    assert not B.supports_heatmap(HELP_CLI11)
    with_heat = HELP_CLI11 + "  --heatmap TEXT              write per-pixel cycles, nodes visited and hash lookups\n"
    assert B.supports_heatmap(with_heat)
    assert B.parse_models(with_heat) == ["cycle", "functional", "sampled"]


WRITE_HEATMAP = ("import pathlib, sys; d = pathlib.Path(sys.argv[1]); d.mkdir(parents=True, exist_ok=True); "
                 "[(d / n).write_text('x') for n in sys.argv[2:]]; print('{\"model\": \"cycle\"}')")


def heat_step(tmp_path, names):
    hp = M.heatmap_paths("primary")
    return M.Step("replay cycle primary hash", "replay",
                  ["python3", "-c", WRITE_HEATMAP, str(tmp_path / M.HEATMAP_DIR), *names],
                  "replay/cycle/primary-hash.json", meta={"ray_type": "primary", "model": "cycle"},
                  products=[{"kind": "heatmap", "path": hp["sidecar"], "exr": hp["exr"], "data": hp["data"],
                             "replay": "replay/cycle/primary-hash.json"}])


def test_run_step_checks_the_heatmap_files_and_index_lists_them(tmp_path):
    all3 = ["primary-hash.exr", "primary-hash.exr.f32", "primary-hash.exr.f32.json"]
    ok = heat_step(tmp_path / "a", all3)
    o = M.run_step(ok, tmp_path / "a", 30)
    assert o.status == "ok", o.message
    M.write_index(tmp_path / "a", [ok], {ok.id: o}, {}, None, 1.0)
    files = json.loads((tmp_path / "a" / "index.json").read_text())["files"]
    assert [f["kind"] for f in files] == ["replay", "heatmap"]
    assert files[1]["path"] == "replay/heatmaps/primary-hash.exr.f32.json"
    assert files[1]["exr"] == "replay/heatmaps/primary-hash.exr" and files[1]["ray_type"] == "primary"
    assert files[1]["command"] == ok.command()
    # A replay that exits 0 without writing the EXR fails, naming the file.
    o = M.run_step(heat_step(tmp_path / "b", all3[1:]), tmp_path / "b", 30)
    assert o.status == "failed" and "replay/heatmaps/primary-hash.exr.f32.json" in o.message
