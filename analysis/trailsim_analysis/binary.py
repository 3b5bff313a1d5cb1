"""Finding the trailsim binary and asking it what it can do (shared helper:
imports no other module of the package, so every module may use it)."""

from __future__ import annotations

import json
import os
import re
import subprocess
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[2]


def find_trailsim(given: str | None) -> Path:
    """--trailsim, else $TRAILSIM, else $TRAILSIM_BUILD_DIR/bin/trailsim (build/
    when unset), relative paths taken from the repository root."""
    cand = given or os.environ.get("TRAILSIM")
    if not cand:
        cand = str(Path(os.environ.get("TRAILSIM_BUILD_DIR") or "build") / "bin" / "trailsim")
    p = Path(cand)
    if not p.is_absolute():
        p = (Path.cwd() / p) if (Path.cwd() / p).exists() else REPO_ROOT / p
    return p


def replay_help(trailsim: Path) -> str:
    p = subprocess.run([str(trailsim), "replay", "--help"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                       text=True, timeout=60)
    return p.stdout


def parse_models(help_text: str) -> list[str]:
    """The model names `trailsim replay --help` lists for --model. CLI11 shows
    the IsMember choices as ``{a,b,c}`` after the option; the description reads
    "model to run: NAME: help; NAME: help". Returns [] when neither is found."""
    for line_no, line in enumerate(help_text.splitlines()):
        if "--model" not in line:
            continue
        block = " ".join(help_text.splitlines()[line_no:line_no + 6])
        m = re.search(r"\{([A-Za-z0-9_,\s-]+)\}", block)
        if m:
            names = [n.strip() for n in m.group(1).split(",") if n.strip()]
            if names:
                return names
        m = re.search(r"model to run:\s*(.*)", block)
        if m:
            names = re.findall(r"(?:^|;\s*)([A-Za-z0-9_-]+):", m.group(1))
            if names:
                return names
    return []


def discover_models(trailsim: Path) -> list[str]:
    return parse_models(replay_help(trailsim))


def supports_heatmap(help_text: str) -> bool:
    """Whether `trailsim replay --help` lists --heatmap (older builds do not)."""
    return re.search(r"(^|[\s,])--heatmap\b", help_text, re.M) is not None


def trailsim_version(trailsim: Path) -> str | None:
    try:
        p = subprocess.run([str(trailsim), "--version"], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                           text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return p.stdout.strip() or None


def trailsim_json(trailsim: Path, *args: str) -> dict | None:
    try:
        p = subprocess.run([str(trailsim), *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                           timeout=60)
        return json.loads(p.stdout) if p.returncode == 0 else None
    except (OSError, ValueError, subprocess.TimeoutExpired):
        return None
