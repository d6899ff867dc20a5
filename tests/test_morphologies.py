"""The morphology catalogue, lookup, derived morphologies and substrate positions.

Reference: docs/construction.md (Sensors, Morphologies) and docs/hyperneat.md (the substrate).
The expected values below are written out from those pages, not read back from the library.
"""

from __future__ import annotations

import math
import re
from collections import Counter

import numpy as np
import pytest

from swarmenv.morphologies import CATALOGUE, Morphology, Sensor, get, names, sectors

# docs/construction.md, Sensors: default range (m) and opening (rad) per type.
SPEC_RANGE = {"proximity": 1.0, "ultrasonic": 4.0, "colour_proximity": 3.0, "colour_ranged": 3.0,
              "camera": 3.0, "construction": 3.0}
SPEC_FOV = {"proximity": 0.2, "ultrasonic": 1.2, "colour_proximity": 3.0, "colour_ranged": 1.5,
            "camera": 1.5, "construction": 2 * math.pi}
# docs/hyperneat.md: one substrate ring per type.
SPEC_RING = {"proximity": 1.0, "ultrasonic": 0.9, "colour_ranged": 0.8, "camera": 0.7,
             "colour_proximity": 0.6, "construction": 0.5, "sector": 1.0}
CONSTRUCTION_TYPES = tuple(SPEC_RANGE)

# docs/construction.md, Morphologies: (type, bearing in degrees) per paper ID.
_M3 = [("colour_proximity", 0), ("colour_ranged", 0), ("camera", 0), ("construction", 0)]
SPEC_MORPHOLOGIES = {
    1: [("proximity", 40), ("proximity", -40), ("proximity", 140), ("proximity", -140),
        ("proximity", 180), ("ultrasonic", 0), ("ultrasonic", 90), ("ultrasonic", -90),
        ("colour_ranged", 15), ("camera", -15), ("construction", 0)],
    2: [("proximity", 40), ("proximity", -40), ("proximity", 120), ("proximity", -120),
        ("ultrasonic", 0), ("colour_ranged", 0), ("camera", 0), ("construction", 0)],
    3: _M3,
    4: [*_M3, ("proximity", 90), ("proximity", -90)],
}
SPEC_COUNTS = {1: 11, 2: 8, 3: 4, 4: 6}
M5_ON_AT_START = {"proximity@40", "proximity@-40", "ultrasonic@90", "ultrasonic@-90",
                  "colour_ranged@15", "camera@-15", "construction@0"}
SECTOR_FAMILY = [(n, r) for n in (3, 6, 10) for r in (20, 50)]


def norm_deg(b: float) -> float:
    """Bearing folded into (-180, 180], rounded so that float noise does not split equal angles."""
    b = round(float(b) % 360.0, 9) % 360.0
    return b - 360.0 if b > 180.0 else b


def layout(m: Morphology) -> Counter:
    return Counter((s.type, norm_deg(s.bearing)) for s in m.sensors)


# ---------------------------------------------------------------- the catalogue


@pytest.mark.parametrize("mid", [1, 2, 3, 4])
def test_catalogue_matches_spec_table(mid):
    m = get(mid)
    assert len(m) == m.n_sensors == SPEC_COUNTS[mid]
    assert layout(m) == Counter((t, norm_deg(b)) for t, b in SPEC_MORPHOLOGIES[mid])
    assert all(m.flags)


@pytest.mark.parametrize("mid", [1, 2, 3, 4, 5])
def test_catalogue_sensors_use_the_spec_range_and_fov(mid):
    for s in get(mid).sensors:
        assert s.range_m == pytest.approx(SPEC_RANGE[s.type])
        assert s.fov_rad == pytest.approx(SPEC_FOV[s.type])


def test_morphology_5_is_morphology_1_with_seven_sensors_on():
    m1, m5 = get(1), get(5)
    # one flag per sensor of morphology 1, in morphology 1's order (the genome's flags index them)
    assert m5.sensors == m1.sensors
    assert len(m5.flags) == 11
    on = {s.label for s, f in zip(m5.sensors, m5.flags, strict=True) if f}
    assert on == M5_ON_AT_START
    assert sum(m5.flags) == 7
    assert m5.flags[m5.index("construction@0")]
    off = {s.label for s, f in zip(m5.sensors, m5.flags, strict=True) if not f}
    assert off == {"proximity@140", "proximity@-140", "proximity@180", "ultrasonic@0"}
    assert [s.label for s in m5.active().sensors] == [s.label for s in m1.sensors if s.label in on]


def test_names_lists_ids_and_sector_family():
    listed = names()
    assert listed[:5] == ["1", "2", "3", "4", "5"]
    assert {f"sectors-{n}-r{r}" for n, r in SECTOR_FAMILY} <= set(listed)
    assert set(listed) == set(CATALOGUE)


# ---------------------------------------------------------------- lookup


@pytest.mark.parametrize("mid", [1, 2, 3, 4, 5])
def test_get_by_int_and_by_string_agree(mid):
    assert get(mid) == get(str(mid))
    assert get(mid).name == str(mid)


def test_get_by_sector_name():
    m = get("sectors-3-r20")
    assert m.name == "sectors-3-r20"
    assert len(m) == 3
    assert {s.type for s in m.sensors} == {"sector"}


def test_get_passes_a_morphology_through():
    custom = Morphology("custom", (Sensor("proximity", 10), Sensor("camera", -20)))
    assert get(custom) is custom
    assert get(get(3)) is get(3)


@pytest.mark.parametrize("bad", ["bogus", "6", 0, 99, "sectors", "sectors-3", "morphology-1"])
def test_get_unknown_raises_value_error_naming_it_and_listing_valid(bad):
    with pytest.raises(ValueError) as info:
        get(bad)
    msg = str(info.value)
    # the bad value as a token of its own, not as part of a valid name such as sectors-6-r20
    assert re.search(rf"(?<![\w-]){re.escape(str(bad))}(?![\w-])", msg), msg
    for name in names():
        assert name in msg


# ---------------------------------------------------------------- the sector family


@pytest.mark.parametrize(("n", "r"), SECTOR_FAMILY)
def test_sector_morphology_sensors(n, r):
    m = get(f"sectors-{n}-r{r}")
    assert m == sectors(n, r)
    assert len(m) == n
    for s in m.sensors:
        assert s.type == "sector"
        assert s.fov_rad == pytest.approx(2 * math.pi / n)
        assert s.range_m == pytest.approx(r)
    assert all(m.flags)


@pytest.mark.parametrize(("n", "r"), SECTOR_FAMILY)
def test_heading_lies_exactly_between_two_sectors(n, r):
    bearings = [norm_deg(s.bearing) for s in get(f"sectors-{n}-r{r}").sensors]
    half = 180.0 / n
    assert all(abs(b) > 1e-9 for b in bearings)  # no sector centred on the heading
    # the sectors either side of the heading are centred half a sector off, symmetrically
    assert sum(math.isclose(b, half) for b in bearings) == 1
    assert sum(math.isclose(b, -half) for b in bearings) == 1
    assert min(abs(b) for b in bearings) == pytest.approx(half)
    # the whole layout is mirror-symmetric about the heading
    assert Counter(bearings) == Counter(norm_deg(-b) for b in bearings)


@pytest.mark.parametrize(("n", "r"), SECTOR_FAMILY)
def test_sectors_tile_the_circle(n, r):
    m = get(f"sectors-{n}-r{r}")
    width = 360.0 / n
    ordered = sorted(s.bearing % 360.0 for s in m.sensors)
    gaps = np.diff([*ordered, ordered[0] + 360.0])
    np.testing.assert_allclose(gaps, width)
    assert sum(s.fov_rad for s in m.sensors) == pytest.approx(2 * math.pi)
    # every direction (off the boundaries) lies in exactly one sector
    for angle in np.arange(0.05, 360.0, 0.5):
        inside = [abs(norm_deg(angle - s.bearing)) < 0.5 * math.degrees(s.fov_rad) for s in m.sensors]
        assert sum(inside) == 1, angle


# ---------------------------------------------------------------- derived morphologies


def test_without_by_label_removes_that_sensor_and_keeps_order():
    m1 = get(1)
    m = m1.without("proximity@40")
    assert len(m) == 10
    assert "proximity@40" not in m.labels
    assert list(m.labels) == [lab for lab in m1.labels if lab != "proximity@40"]
    assert len(m1) == 11  # the original is untouched


def test_without_by_index_label_and_sensor_agree():
    m1 = get(1)
    by_index = m1.without(0)
    assert by_index.sensors == m1.without("proximity@40").sensors
    assert by_index.sensors == m1.without(Sensor("proximity", 40)).sensors
    assert m1.without(-1).labels == m1.labels[:-1]  # negative index: the last sensor
    several = m1.without(1, "construction@0", 5)
    assert set(m1.labels) - set(several.labels) == {"proximity@-40", "construction@0", "ultrasonic@0"}
    assert len(several) == 8


def test_without_keeps_remaining_flags():
    m5 = get(5)
    m = m5.without("proximity@140")
    expected = tuple(f for lab, f in zip(m5.labels, m5.flags, strict=True) if lab != "proximity@140")
    assert m.flags == expected
    assert sum(m.flags) == 7


def test_without_unknown_label_errors_listing_labels():
    m3 = get(3)
    with pytest.raises((KeyError, ValueError)) as info:
        m3.without("proximity@45")
    msg = str(info.value)
    assert "proximity@45" in msg
    for label in m3.labels:
        assert label in msg


def test_without_every_sensor_errors():
    m3 = get(3)
    with pytest.raises(ValueError):
        m3.without(0, 1, 2, 3)
    with pytest.raises(ValueError):
        m3.without(*m3.labels)
    assert len(m3.without(0, 1, 2)) == 1


def test_disabled_keeps_length_and_turns_flags_off():
    m1 = get(1)
    m = m1.disabled("ultrasonic@0", 0)
    assert len(m) == len(m1)
    assert m.sensors == m1.sensors
    assert m.labels == m1.labels
    off = {i for i, f in enumerate(m.flags) if not f}
    assert off == {0, m1.index("ultrasonic@0")}
    assert all(m1.flags)  # the original is untouched


def test_disabled_composes_with_existing_flags():
    m5 = get(5)
    m = m5.disabled("camera@-15")
    assert len(m) == 11
    expected = tuple(f and lab != "camera@-15" for lab, f in zip(m5.labels, m5.flags, strict=True))
    assert m.flags == expected
    assert sum(m.flags) == 6
    # disabling an already-off sensor changes nothing
    assert m5.disabled("proximity@180").flags == m5.flags


def test_disabled_unknown_label_errors():
    with pytest.raises((KeyError, ValueError)):
        get(2).disabled("sector@0")


# ---------------------------------------------------------------- substrate positions


def _all_catalogue_sensors():
    for mid in [1, 2, 3, 4, 5, *(f"sectors-{n}-r{r}" for n, r in SECTOR_FAMILY)]:
        yield from get(mid).sensors


def test_substrate_position_is_ring_at_bearing():
    for s in _all_catalogue_sensors():
        rho, theta = SPEC_RING[s.type], math.radians(s.bearing)
        assert s.substrate_xy == pytest.approx((rho * math.cos(theta), rho * math.sin(theta)), abs=1e-12)


def test_construction_sensor_at_0_has_the_same_position_in_morphologies_1_to_4():
    positions = [get(mid).substrate_positions()[get(mid).index("construction@0")] for mid in (1, 2, 3, 4)]
    for p in positions:
        assert p == pytest.approx((0.5, 0.0))


def test_same_sensor_same_position_across_morphologies():
    seen: dict[str, tuple[float, float]] = {}
    shared = Counter()
    for mid in (1, 2, 3, 4, 5):
        m = get(mid)
        for label, pos in zip(m.labels, m.substrate_positions(), strict=True):
            if label in seen:
                shared[label] += 1
                assert pos == pytest.approx(seen[label], abs=1e-12), (mid, label)
            seen[label] = pos
    # the check is not vacuous: these sensors occur in several morphologies
    for label in ("construction@0", "camera@0", "colour_ranged@0", "ultrasonic@0", "proximity@40"):
        assert shared[label] >= 1


@pytest.mark.parametrize("mid", [1, 2, 3, 4])
def test_positions_within_a_morphology_are_distinct(mid):
    pos = np.array(get(mid).substrate_positions())
    dists = np.linalg.norm(pos[:, None] - pos[None], axis=-1)
    assert dists[~np.eye(len(pos), dtype=bool)].min() > 1e-6


@pytest.mark.parametrize("bearing", [0, 15, -15, 90, 180])
def test_different_types_at_one_bearing_get_different_positions(bearing):
    pos = [Sensor(t, bearing).substrate_xy for t in CONSTRUCTION_TYPES]
    for i in range(len(pos)):
        for j in range(i + 1, len(pos)):
            assert math.dist(pos[i], pos[j]) > 1e-6, (CONSTRUCTION_TYPES[i], CONSTRUCTION_TYPES[j])


def test_substrate_is_mirror_symmetric_about_the_heading():
    m1 = get(1)
    pos = dict(zip(m1.labels, m1.substrate_positions(), strict=True))
    for left, right in (("proximity@40", "proximity@-40"), ("ultrasonic@90", "ultrasonic@-90"),
                        ("proximity@140", "proximity@-140")):
        assert pos[left][0] == pytest.approx(pos[right][0])
        assert pos[left][1] == pytest.approx(-pos[right][1])
        assert pos[left][1] > 0  # counter-clockwise bearings are on the left (+y)


# ---------------------------------------------------------------- validation


def test_unknown_sensor_type_errors_listing_types():
    with pytest.raises(ValueError) as info:
        Sensor("lidar", 0)
    msg = str(info.value)
    assert "lidar" in msg
    for t in SPEC_RING:
        assert t in msg


@pytest.mark.parametrize("field", ["range", "fov"])
@pytest.mark.parametrize("value", [0.0, -1.0, math.nan, math.inf])
def test_non_positive_or_non_finite_range_and_fov_error(field, value):
    with pytest.raises(ValueError):
        Sensor("proximity", 0, **{field: value})


def test_explicit_range_and_fov_override_the_type_defaults():
    s = Sensor("proximity", 30, range=2.5, fov=0.4)
    assert (s.range_m, s.fov_rad) == (2.5, 0.4)
    d = Sensor("proximity", 30)
    assert (d.range_m, d.fov_rad) == pytest.approx((1.0, 0.2))


def test_morphology_validation():
    with pytest.raises(ValueError):
        Morphology("empty", ())
    with pytest.raises(ValueError):
        Morphology("short-flags", (Sensor("proximity", 0), Sensor("camera", 0)), (True,))
