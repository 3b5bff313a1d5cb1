import json

import numpy as np
import pytest

from trailsim_analysis import heatmap as H

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def tiny_raw(tmp_path, w=4, h=3):
    # Channel-interleaved, row-major from the top: value(x, y, c) at (y*W + x)*C + c.
    data = np.zeros((h, w, 3), dtype="<f4")
    for y in range(h):
        for x in range(w):
            data[y, x] = (10 * y + x, 100 + x, y)
    p = tmp_path / "heat.f32"
    data.tofile(p)
    (tmp_path / "heat.f32.json").write_text(json.dumps(
        {"width": w, "height": h, "channels": ["cycles", "nodes", "hash_lookups"]}))
    return p


def test_read_raw_layout(tmp_path):
    chans, meta = H.read_raw(tiny_raw(tmp_path))
    assert list(chans) == ["cycles", "nodes", "hash_lookups"]
    assert chans["cycles"].shape == (3, 4)
    assert chans["cycles"][2, 1] == 21  # row 2, column 1
    assert chans["nodes"][0, 3] == 103
    assert chans["hash_lookups"][1, 0] == 1


def test_read_raw_through_sidecar(tmp_path):
    tiny_raw(tmp_path)
    chans, _ = H.read_raw(tmp_path / "heat.f32.json")
    assert chans["cycles"][1, 2] == 12


def test_preview_writes_one_png_per_channel(tmp_path):
    pngs = H.preview_raw(tiny_raw(tmp_path), tmp_path / "out")
    assert [p.name for p in pngs] == ["heat.f32.cycles.png", "heat.f32.nodes.png", "heat.f32.hash_lookups.png"]
    for p in pngs:
        assert p.read_bytes()[:8] == PNG_MAGIC


def test_write_heatmap_png_from_array(tmp_path):
    out = H.write_heatmap_png(np.arange(12, dtype=float).reshape(3, 4), tmp_path / "a.png", title="cycles",
                              units="cycles per pixel")
    assert out.read_bytes()[:8] == PNG_MAGIC
    out = H.write_heatmap_png(np.arange(12, dtype=float).reshape(3, 4), tmp_path / "log.png", log=True)
    assert out.is_file()


def test_wrong_size_is_refused(tmp_path):
    p = tiny_raw(tmp_path)
    p.write_bytes(p.read_bytes()[:-4])
    with pytest.raises(H.HeatmapFormatError, match="need 144"):
        H.read_raw(p)


def test_raw_without_sidecar_needs_sizes(tmp_path):
    p = tmp_path / "plain.f32"
    np.ones((2, 5), dtype="<f4").tofile(p)
    chans, _ = H.read_raw(p, width=5, height=2, channels=["cycles"])
    assert chans["cycles"].shape == (2, 5)
    with pytest.raises(H.HeatmapFormatError):
        H.read_raw(p)


def test_write_raw_round_trip(tmp_path):
    a = np.random.default_rng(1).random((5, 7)).astype("<f4")
    data, side = H.write_raw(tmp_path / "x.f32", {"cycles": a, "nodes": a * 2})
    chans, meta = H.read_raw(side)
    assert meta["width"] == 7 and meta["height"] == 5
    np.testing.assert_array_equal(chans["nodes"], (a * 2).astype(np.float64))


def spread_raw(tmp_path, w=6, h=4):
    """A synthetic heat map like trailsim's: cycles spanning 4 orders of
    magnitude (log scale), nodes 1..24 (linear), hash lookups with zeros."""
    cycles = np.logspace(0, 4, w * h).reshape(h, w)
    nodes = np.arange(1, w * h + 1, dtype=float).reshape(h, w)
    lookups = (np.arange(w * h) % 3).reshape(h, w).astype(float)
    cycles[0, 0] = 0  # a pixel without a ray
    return H.write_raw(tmp_path / "spread.exr.f32", {"cycles": cycles, "nodes": nodes, "hash_lookups": lookups},
                       units={"cycles": "cycles, load to retire"}, data="spread.exr.f32", exr="spread.exr")


def test_wants_log_needs_two_orders_of_magnitude():
    assert H.wants_log(np.array([[0.0, 1.0, 1000.0]]))        # zeros do not count
    assert not H.wants_log(np.array([[1.0, 50.0, 100.0]]))    # exactly 100x: linear
    assert not H.wants_log(np.zeros((2, 2)))
    assert H.value_span(np.array([[0.0, 2.0, 8.0]])) == 4.0


def test_preview_channels_auto_log_and_stats(tmp_path):
    data, side = spread_raw(tmp_path)
    chans = H.preview_channels(side, tmp_path / "png", log="auto", title="synthetic")
    by = {c["channel"]: c for c in chans}
    assert list(by) == ["cycles", "nodes", "hash_lookups"]
    assert by["cycles"]["log"] and not by["nodes"]["log"] and not by["hash_lookups"]["log"]
    assert by["cycles"]["units"] == "cycles, load to retire"        # from the sidecar
    assert by["nodes"]["units"] == H.DEFAULT_UNITS["nodes"]         # default
    assert by["nodes"]["sum"] == sum(range(1, 25)) and by["nodes"]["min"] == 1 and by["nodes"]["max"] == 24
    assert by["hash_lookups"]["zero"] == 8 and by["cycles"]["zero"] == 1 and by["cycles"]["pixels"] == 24
    for c in chans:
        assert c["png"].name == f"spread.exr.f32.{c['channel']}.png"
        assert c["png"].read_bytes()[:8] == PNG_MAGIC
    # The data file gives the same as its sidecar; log per channel and forced.
    again = H.preview_channels(data, tmp_path / "png2", log={"nodes": True})
    assert [c["log"] for c in again] == [False, True, False]
    assert [c["log"] for c in H.preview_channels(data, tmp_path / "png3", log=True)] == [True, True, True]
    with pytest.raises(ValueError, match="log must be"):
        H.preview_channels(data, tmp_path / "png4", log="sometimes")


def test_preview_raw_stays_linear_by_default(tmp_path):
    _, side = spread_raw(tmp_path)
    pngs = H.preview_raw(side, tmp_path / "lin")
    assert [p.name for p in pngs] == [f"spread.exr.f32.{c}.png" for c in ("cycles", "nodes", "hash_lookups")]


def test_heatmap_cli_log_option(tmp_path, capsys):
    from trailsim_analysis import cli
    _, side = spread_raw(tmp_path)
    assert cli.main(["heatmap", str(side), "-o", str(tmp_path / "cli"), "--log", "auto"]) == 0
    assert len(capsys.readouterr().out.split()) == 3
    assert len(list((tmp_path / "cli").glob("*.png"))) == 3
