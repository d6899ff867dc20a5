"""The morphology catalogue: the papers' IDs 1-5 and the minimal-sensor ``sectors-N-rR`` family."""

from __future__ import annotations

import re

from swarmenv.morphologies.core import Morphology, Sensor

__all__ = ["CATALOGUE", "SECTOR_COUNTS", "SECTOR_RANGES", "get", "names", "sectors"]

SECTOR_COUNTS = (3, 6, 10)
SECTOR_RANGES = (20, 50)


def _m1() -> tuple[Sensor, ...]:
    return (
        Sensor("proximity", 40),
        Sensor("proximity", -40),
        Sensor("proximity", 140),
        Sensor("proximity", -140),
        Sensor("proximity", 180),
        Sensor("ultrasonic", 0),
        Sensor("ultrasonic", 90),
        Sensor("ultrasonic", -90),
        Sensor("colour_ranged", 15),
        Sensor("camera", -15),
        Sensor("construction", 0),
    )


_M3 = (
    Sensor("colour_proximity", 0),
    Sensor("colour_ranged", 0),
    Sensor("camera", 0),
    Sensor("construction", 0),
)

# Morphology 5 starts with these of morphology 1's sensors on (docs/construction.md).
M5_START = ("proximity@40", "proximity@-40", "ultrasonic@90", "ultrasonic@-90",
            "colour_ranged@15", "camera@-15", "construction@0")
M5_ALWAYS_ON = "construction@0"

CATALOGUE: dict[str, Morphology] = {
    "1": Morphology("1", _m1()),
    "2": Morphology(
        "2",
        (
            Sensor("proximity", 40),
            Sensor("proximity", -40),
            Sensor("proximity", 120),
            Sensor("proximity", -120),
            Sensor("ultrasonic", 0),
            Sensor("colour_ranged", 0),
            Sensor("camera", 0),
            Sensor("construction", 0),
        ),
    ),
    "3": Morphology("3", _M3),
    "4": Morphology("4", (*_M3, Sensor("proximity", 90), Sensor("proximity", -90))),
    "5": Morphology("5", _m1(), tuple(s.label in M5_START for s in _m1())),
}


def sectors(n: int, r: float) -> Morphology:
    """``n`` sector block detectors of range ``r``, the heading exactly between two sectors."""
    if n < 1:
        raise ValueError(f"a sector morphology needs at least one sector, got {n}")
    width = 360.0 / n
    bearings = [((i + 0.5) * width + 180.0) % 360.0 - 180.0 for i in range(n)]
    name = f"sectors-{n}-r{r:g}"
    return Morphology(name, tuple(Sensor("sector", b, range=float(r), fov=2 * 3.141592653589793 / n)
                                  for b in bearings))


for _n in SECTOR_COUNTS:
    for _r in SECTOR_RANGES:
        CATALOGUE[f"sectors-{_n}-r{_r}"] = sectors(_n, _r)

_SECTORS_RE = re.compile(r"^sectors-(\d+)-r(\d+(?:\.\d+)?)$")


def names() -> list[str]:
    """Every catalogue name (IDs as strings, then the sector family)."""
    return list(CATALOGUE)


def get(key: int | str | Morphology) -> Morphology:
    """Look a morphology up by ID (``3``), name (``"sectors-3-r20"``) or pass one through."""
    if isinstance(key, Morphology):
        return key
    if isinstance(key, bool) or not isinstance(key, (int, str)):
        raise TypeError(f"morphology must be an ID, a name or a Morphology, got {key!r}")
    name = str(key).strip()
    if name in CATALOGUE:
        return CATALOGUE[name]
    match = _SECTORS_RE.match(name)
    if match:
        return sectors(int(match.group(1)), float(match.group(2)))
    raise ValueError(
        f"unknown morphology {key!r}; valid: {', '.join(CATALOGUE)}, or sectors-N-rR"
    )
