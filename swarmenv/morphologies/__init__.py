"""Sensor morphologies: dataclasses, the catalogue and lookup by ID or name."""

from swarmenv.morphologies.catalogue import CATALOGUE, get, names, sectors
from swarmenv.morphologies.core import SENSOR_TYPES, Morphology, Sensor, SensorType

__all__ = ["CATALOGUE", "SENSOR_TYPES", "Morphology", "Sensor", "SensorType", "get", "names",
           "sectors"]
