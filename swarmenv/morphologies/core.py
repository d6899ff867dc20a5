"""Sensor morphologies as data: sensor types, sensors, morphologies and derived variants."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

__all__ = ["SENSOR_TYPES", "Morphology", "Sensor", "SensorType"]

# Object classes a sensor can see (bitmask shared with swarmenv.sensing.geometry).
FREE_BLOCKS, ZONE_BLOCKS, ROBOTS, WALLS = 1, 2, 4, 8
EVERYTHING = FREE_BLOCKS | ZONE_BLOCKS | ROBOTS | WALLS


@dataclass(frozen=True)
class SensorType:
    """A kind of sensor: cone geometry, what it sees and its ring on the HyperNEAT substrate."""

    name: str
    """Identifier used in morphologies and sensor labels."""
    range: float
    """Default range in metres (from the robot's edge)."""
    fov: float
    """Default opening angle of the cone in radians."""
    ring: float
    """Radius of this type's ring on the substrate (docs/hyperneat.md)."""
    sees: int
    """Bitmask of the object classes the cone can detect."""
    description: str = ""
    """What the sensor returns, in one line."""


SENSOR_TYPES: dict[str, SensorType] = {
    t.name: t
    for t in (
        SensorType("proximity", 1.0, 0.2, 1.0, EVERYTHING, "1 - d/range to the closest object"),
        SensorType("ultrasonic", 4.0, 1.2, 0.9, EVERYTHING, "1 within 0.2 m, else 1 - (d-0.2)/3.8"),
        SensorType("colour_proximity", 3.0, 3.0, 0.6, FREE_BLOCKS, "1 - d/range to a free block"),
        SensorType("colour_ranged", 3.0, 1.5, 0.8, EVERYTHING, "code of the closest object"),
        SensorType("camera", 3.0, 1.5, 0.7, EVERYTHING, "robots seen / robots seen blocks need"),
        SensorType("construction", 3.0, 2 * math.pi, 0.5, ZONE_BLOCKS, "1 - (d/range)^2 to a zone"),
        SensorType("sector", 20.0, 2 * math.pi / 3, 1.0, FREE_BLOCKS, "1 if a free block in sector"),
    )
}


@dataclass(frozen=True)
class Sensor:
    """One sensor of a robot: a type at a bearing, optionally with its own range or opening."""

    type: str
    """Sensor type, a key of SENSOR_TYPES."""
    bearing: float
    """Bearing of the cone's axis in degrees, counter-clockwise, 0 = forward."""
    range: float | None = None
    """Range in metres; None takes the type's default."""
    fov: float | None = None
    """Opening angle in radians; None takes the type's default."""

    def __post_init__(self) -> None:
        if self.type not in SENSOR_TYPES:
            raise ValueError(
                f"unknown sensor type {self.type!r}; valid types: {', '.join(SENSOR_TYPES)}"
            )
        for name in ("range", "fov"):
            value = getattr(self, name)
            if value is not None and not (value > 0 and math.isfinite(value)):
                raise ValueError(f"sensor {name} must be a positive number, got {value!r}")

    @property
    def spec(self) -> SensorType:
        """The sensor's type record."""
        return SENSOR_TYPES[self.type]

    @property
    def range_m(self) -> float:
        """Effective range in metres."""
        return self.spec.range if self.range is None else self.range

    @property
    def fov_rad(self) -> float:
        """Effective opening angle in radians."""
        return self.spec.fov if self.fov is None else self.fov

    @property
    def label(self) -> str:
        """Name used to pick this sensor out, e.g. ``proximity@-40``."""
        return f"{self.type}@{_fmt(self.bearing)}"

    @property
    def substrate_xy(self) -> tuple[float, float]:
        """Position on the substrate plane: the type's ring at the sensor's bearing."""
        theta = math.radians(self.bearing)
        rho = self.spec.ring
        return (rho * math.cos(theta), rho * math.sin(theta))


def _fmt(x: float) -> str:
    return str(int(x)) if float(x).is_integer() else f"{x:g}"


@dataclass(frozen=True)
class Morphology:
    """A robot's sensor layout; ``enabled`` masks sensors that read 0 (co-adaptation, damage)."""

    name: str
    """Catalogue name or a description of how it was derived."""
    sensors: tuple[Sensor, ...]
    """The sensors, in observation order."""
    enabled: tuple[bool, ...] | None = field(default=None)
    """Per-sensor on/off flags; None means all on. Off sensors stay in the observation as 0."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "sensors", tuple(self.sensors))
        if not self.sensors:
            raise ValueError(f"morphology {self.name!r} has no sensors")
        if self.enabled is not None:
            flags = tuple(bool(f) for f in self.enabled)
            if len(flags) != len(self.sensors):
                raise ValueError(
                    f"morphology {self.name!r}: {len(flags)} enabled flags for "
                    f"{len(self.sensors)} sensors"
                )
            object.__setattr__(self, "enabled", flags)

    def __len__(self) -> int:
        return len(self.sensors)

    @property
    def n_sensors(self) -> int:
        """Number of observation entries."""
        return len(self.sensors)

    @property
    def flags(self) -> tuple[bool, ...]:
        """Per-sensor on/off flags (all True unless masked)."""
        return self.enabled if self.enabled is not None else (True,) * len(self.sensors)

    @property
    def labels(self) -> tuple[str, ...]:
        """Each sensor's label, in observation order."""
        return tuple(s.label for s in self.sensors)

    def index(self, key: int | str | Sensor) -> int:
        """Index of a sensor given by index, label (``proximity@40``) or Sensor."""
        if isinstance(key, bool):
            raise TypeError("sensor key must be an index, a label or a Sensor")
        if isinstance(key, int):
            if not -len(self.sensors) <= key < len(self.sensors):
                raise IndexError(
                    f"sensor index {key} out of range for {len(self.sensors)} sensors"
                )
            return key % len(self.sensors)
        if isinstance(key, Sensor):
            key = key.label
        for i, label in enumerate(self.labels):
            if label == key:
                return i
        raise KeyError(f"morphology {self.name!r} has no sensor {key!r}; it has {list(self.labels)}")

    def without(self, *keys: int | str | Sensor) -> Morphology:
        """A morphology with the given sensors removed (by index, label or Sensor)."""
        drop = {self.index(k) for k in keys}
        keep = [i for i in range(len(self.sensors)) if i not in drop]
        if not keep:
            raise ValueError("cannot remove every sensor of a morphology")
        flags = self.flags
        desc = ",".join(self.sensors[i].label for i in sorted(drop))
        return Morphology(
            f"{self.name}-without-{desc}",
            tuple(self.sensors[i] for i in keep),
            None if self.enabled is None else tuple(flags[i] for i in keep),
        )

    def disabled(self, *keys: int | str | Sensor) -> Morphology:
        """A damaged copy: same observation layout, the given sensors always read 0."""
        off = {self.index(k) for k in keys}
        flags = tuple(f and i not in off for i, f in enumerate(self.flags))
        desc = ",".join(self.sensors[i].label for i in sorted(off))
        return replace(self, name=f"{self.name}-disabled-{desc}", enabled=flags)

    def with_flags(self, flags: tuple[bool, ...] | list[bool]) -> Morphology:
        """The same sensors with the given on/off flags."""
        return replace(self, enabled=tuple(bool(f) for f in flags))

    def active(self) -> Morphology:
        """Only the enabled sensors, as a morphology of its own."""
        flags = self.flags
        return Morphology(
            self.name if all(flags) else f"{self.name}-active",
            tuple(s for s, f in zip(self.sensors, flags, strict=True) if f),
        )

    def substrate_positions(self) -> list[tuple[float, float]]:
        """Each sensor's (x, y) on the substrate, in observation order."""
        return [s.substrate_xy for s in self.sensors]
