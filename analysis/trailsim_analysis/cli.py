"""python -m trailsim_analysis SUBCOMMAND ...

  main-job   run every method on every ray type of a scene, then chart and report
  report     write report.html from a folder of trailsim JSON files (+ index.json)
  charts     draw the charts of such a folder as PNG files
  heatmap    PNG previews of a raw float32 heat map (see analysis/README.md)
  sweep      run a parameter sweep (YAML) of replays on Dask; table, charts, report.html (sweep --help)
  sweep-report  write a sweep's report.html again from its output folder
  whatifs    run the six ready-made what-ifs on one scene; one report with a reading of each chart
  paper-table  per preset, scene and ray type: the stack's M rays/s and each method's difference (CSV, HTML)
"""

from __future__ import annotations

import argparse
import sys


def _report(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="python -m trailsim_analysis report",
                                 description="Write a self-contained HTML report from a folder of trailsim JSON files.")
    ap.add_argument("folder")
    ap.add_argument("--index", help="index JSON (default: FOLDER/index.json; without one, files are classified "
                                    "by their keys)")
    ap.add_argument("-o", "--output", help="HTML file (default: FOLDER/report.html)")
    ap.add_argument("--whatifs", metavar="DIR", help="link the what-if report in DIR (from `whatifs --out DIR`), "
                                                     "with its readings (default: the index's settings.whatifs)")
    a = ap.parse_args(argv)
    from trailsim_analysis import report
    print(report.write_report(a.folder, a.index, a.output, whatifs=a.whatifs))
    return 0


def _charts(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="python -m trailsim_analysis charts",
                                 description="Draw the charts of a folder of trailsim JSON files as PNG files.")
    ap.add_argument("folder")
    ap.add_argument("--index")
    ap.add_argument("-o", "--output", help="folder for the PNG files (default: FOLDER/charts)")
    a = ap.parse_args(argv)
    from pathlib import Path

    from trailsim_analysis import charts, stats
    ds = stats.load_dataset(a.folder, a.index)
    for name, path in charts.draw_all(ds, a.output or Path(a.folder) / "charts").items():
        print(f"{name}: {path}")
    return 0


def _heatmap(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="python -m trailsim_analysis heatmap",
                                 description="PNG previews (one per channel) of a raw float32 heat map with a JSON "
                                             "sidecar (analysis/README.md).")
    ap.add_argument("file", help="data file or its sidecar (DATA.json)")
    ap.add_argument("-o", "--output", help="folder for the PNG files (default: beside the data)")
    ap.add_argument("--width", type=int, help="width, when there is no sidecar")
    ap.add_argument("--height", type=int, help="height, when there is no sidecar")
    ap.add_argument("--channels", help="comma list of channel names, when there is no sidecar")
    ap.add_argument("--log", choices=("off", "on", "auto"), default="off",
                    help="colour scale: linear (off, the default), logarithmic (on), or logarithmic for the channels "
                         "whose positive values span more than 100x (auto)")
    a = ap.parse_args(argv)
    from trailsim_analysis import heatmap
    try:
        pngs = heatmap.preview_raw(a.file, a.output, width=a.width, height=a.height,
                                   channels=a.channels.split(",") if a.channels else None,
                                   log={"off": False, "on": True, "auto": "auto"}[a.log])
    except heatmap.HeatmapFormatError as err:
        print(f"heatmap: {err}", file=sys.stderr)
        return 2
    for p in pngs:
        print(p)
    return 0


def _main_job(argv: list[str]) -> int:
    from trailsim_analysis import main_job
    return main_job.main(argv)


def _sweep(argv: list[str]) -> int:
    from trailsim_analysis import sweep
    return sweep.main(argv)


def _sweep_report(argv: list[str]) -> int:
    from trailsim_analysis import sweep_report
    return sweep_report.main(argv)


def _whatifs(argv: list[str]) -> int:
    from trailsim_analysis import whatifs
    return whatifs.main(argv)


def _paper_table(argv: list[str]) -> int:
    from trailsim_analysis import paper_table
    return paper_table.main(argv)


def _speed_accuracy(argv: list[str]) -> int:
    from trailsim_analysis import speed_accuracy
    return speed_accuracy.main(argv)


COMMANDS = {"speed-accuracy": _speed_accuracy, "main-job": _main_job, "report": _report, "charts": _charts,
            "heatmap": _heatmap, "sweep": _sweep, "sweep-report": _sweep_report, "whatifs": _whatifs,
            "paper-table": _paper_table}


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__.strip())
        return 0 if argv else 2
    cmd = COMMANDS.get(argv[0])
    if cmd is None:
        print(f"unknown subcommand {argv[0]!r}; use one of: {', '.join(COMMANDS)}", file=sys.stderr)
        return 2
    return cmd(argv[1:])
