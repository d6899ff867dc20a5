"""The shipped script library: the paper's morphologies as .swarmorph scripts with their .shape targets.

``load_script("shovel")`` parses ``scripts/shovel.swarmorph``; a path (anything
with a directory part or a file suffix) loads that file instead.
``script_target("shovel")`` is the shape a successful run builds (one copy for
the replicating scripts), or None for a script with no target of its own
(``receive-and-execute``, ``three-task``). See ``scripts/README.md`` for the list and formats.

``SCRIPTS`` are the morphology scripts of the ``assembly`` env; ``TERRAIN_SCRIPTS`` run on the
terrain envs (``three-task``: the three-task scenario, ``python -m swarmenv.terrain``).
"""

from __future__ import annotations

import os
from importlib import resources
from importlib.resources.abc import Traversable
from pathlib import Path

from swarmenv.swarmorph.parser import parse
from swarmenv.swarmorph.program import Program
from swarmenv.swarmorph.shape import Shape, parse_shape

SCRIPTS: tuple[str, ...] = (
    "line",
    "horseshoe",
    "shovel",
    "square",
    "lines-of-three",
    "mini-squares",
    "triangle-replicator",
    "step-replicator",
    "line-replicator",
    "receive-and-execute",
)
TERRAIN_SCRIPTS: tuple[str, ...] = ("three-task",)
LIBRARY: tuple[str, ...] = SCRIPTS + TERRAIN_SCRIPTS
"""Every name ``load_script`` knows."""
SCRIPT_SUFFIX, SHAPE_SUFFIX = ".swarmorph", ".shape"


def _scripts_dir() -> Traversable:
    return resources.files("swarmenv.swarmorph").joinpath("scripts")


def _is_path(name: str | os.PathLike[str]) -> bool:
    text = os.fspath(name)
    return isinstance(name, os.PathLike) or os.sep in text or "/" in text or Path(text).suffix != ""


def _read(name_or_path: str | os.PathLike[str], suffix: str) -> tuple[str, str]:
    """(text, name used in messages) of a library entry or a file."""
    if _is_path(name_or_path):
        path = Path(name_or_path)
        return path.read_text(encoding="utf-8"), str(path)
    name = str(name_or_path)
    if name not in LIBRARY:
        raise ValueError(f"unknown SWARMORPH script {name!r}; valid names: {', '.join(LIBRARY)}")
    entry = _scripts_dir().joinpath(name + suffix)
    return entry.read_text(encoding="utf-8"), f"scripts/{name}{suffix}"


def script_text(name_or_path: str | os.PathLike[str]) -> str:
    """The source text of a library script (or of a script file)."""
    return _read(name_or_path, SCRIPT_SUFFIX)[0]


def load_script(name_or_path: str | os.PathLike[str]) -> Program:
    """The parsed program of a library script or a script file; ScriptError if it is malformed."""
    text, filename = _read(name_or_path, SCRIPT_SUFFIX)
    return parse(text, filename)


def load_shape(name_or_path: str | os.PathLike[str]) -> Shape:
    """A library target shape (by script name) or a .shape file; ShapeError if it is malformed."""
    text, filename = _read(name_or_path, SHAPE_SUFFIX)
    return parse_shape(text, Path(filename).name.removesuffix(SHAPE_SUFFIX), filename)


def script_target(name: str) -> Shape | None:
    """The shape a library script builds (one copy for replicators), or None when it has none."""
    if name not in LIBRARY:
        raise ValueError(f"unknown SWARMORPH script {name!r}; valid names: {', '.join(LIBRARY)}")
    if not _scripts_dir().joinpath(name + SHAPE_SUFFIX).is_file():
        return None
    return load_shape(name)
