"""Scene names as the analysis writes them (shared helper: imports no other
module of the package)."""

from __future__ import annotations

import os
from pathlib import Path

#: Suffixes of the scene files trailsim loads.
SCENE_SUFFIXES = (".glb", ".gltf", ".obj")


def looks_like_path(scene: str) -> bool:
    return "/" in scene or os.sep in scene or scene.lower().endswith(SCENE_SUFFIXES)


def scene_stem(scene: str) -> str:
    return Path(scene).stem if looks_like_path(scene) else scene.split(":")[0]
