"""SWARMORPH-script on the terrain env: conditions from its sensors, Retreat(), Phototaxis at cues and at the
gap, Notify, entities moving as one, the line at the gap, the three-task scenario and its command."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

import swarmenv
from swarmenv.sim.ground import HOLE, REFLECTIVE
from swarmenv.sim.groups import connect, line, pair, poses
from swarmenv.sim.sbot import SBotSpec
from swarmenv.sim.terrain import TerrainConfig
from swarmenv.swarmorph import Condition, decode, encode, format, parse
from swarmenv.swarmorph.interpreter import ScriptController
from swarmenv.swarmorph.library import SCRIPTS, TERRAIN_SCRIPTS, load_script, script_target
from swarmenv.swarmorph.shape import matches, parse_shape
from swarmenv.terrain import run_scenario

SPEC = SBotSpec()
T = TerrainConfig()
R = SPEC.radius
FLAGS = ("hole-detected", "conn-slot-detected", "object-detected", "left-bridge-cue-detected",
         "right-bridge-cue-detected")
STOP = parse("StopExecution();")
LEFT_PIPE, RIGHT_PIPE = T.width / 2 + T.pipe_spacing / 2, T.width / 2 - T.pipe_spacing / 2
PAIR_OFF = (T.pipe_spacing - (2 * R + SPEC.grip_reach)) / 2  # seed's place off its pipe toward the other


def _placed(xy, angle, scripts, robots: int | None = None, **config):
    """A terrain-basic world with robots at ``xy[n, 2]`` facing ``angle[n]`` (any others parked
    at the start), running ``scripts`` (one per placed robot, StopExecution for the others)."""
    xy = np.asarray(xy, dtype=float)
    n = robots or max(4, len(xy))
    env = swarmenv.batched_env("terrain-basic", robots=n, **config)
    env.reset(seed=0)
    full = np.array([[0.2, 0.15 + 0.25 * k] for k in range(n)])
    full[:len(xy)] = xy
    ang = np.zeros(n)
    ang[:len(xy)] = angle
    env.core.place(full[None], ang[None])
    ctl = ScriptController(env.config, list(scripts) + [STOP] * (n - len(scripts)))
    return env, ctl


def _gripped(env, ctl, grips) -> None:
    """Close ``grips`` (robots standing at their poses) and tell the controller its robots grip."""
    connect(env.core.bots[0], grips, env.core.pos[0], env.core.angle[0])
    ctl.reset(1)
    for i, _, _ in grips:
        ctl.robots[0][i].gripper = True


def _run(env, ctl, until, seconds: float):
    """Step until ``until()`` holds; the simulated seconds it took (fails past ``seconds``)."""
    obs = env.core.observe()
    for t in range(round(seconds / env.config.dt)):
        obs, *_ = env.step(ctl.act(obs))
        if until():
            return (t + 1) * env.config.dt
    raise AssertionError(f"not done in {seconds:g} s: {env.core.pos[0].round(3).tolist()}")


def _light_bearing(env, i: int) -> float:
    o = env.core.observe()[0, i]
    return math.atan2(o[5], o[4])


# ------------------------------------------------------------------------- conditions
def test_each_condition_reads_its_sensor_and_a_hole_is_a_hole_code():
    obj = np.array([T.band_x - T.object_diameter / 2, T.width / 4])  # object 0
    xy = [(3.0, 1.0),                                         # plain floor
          (T.bridge_x - 0.1, 0.4),                            # on the reflective floor before the bridge
          (T.bridge_x - 0.05 - R, LEFT_PIPE),                 # front sensor on the left pipe's bar code
          (T.bridge_x - 0.05 - R, RIGHT_PIPE),                # ... on the right pipe's
          (T.gap_x - R + 0.01, 1.0),                          # front sensor over the gap
          (obj[0] - T.object_diameter / 2 - R - 0.05, obj[1])]  # an object 5 cm ahead
    env, ctl = _placed(xy, np.zeros(6), [STOP] * 6)
    obs = env.core.observe()[0]
    ctl.act(obs[None])
    assert obs[1, :4].tolist() == [REFLECTIVE] * 4 and obs[4, 0] == HOLE
    want = [set(), set(), {"left-bridge-cue-detected"}, {"right-bridge-cue-detected"}, {"hole-detected"},
            {"object-detected"}]
    for i, expected in enumerate(want):
        got = {f for f in FLAGS if ctl._holds(ctl.robots[0][i], Condition(f), obs[i])}
        assert got == expected, (i, got)
        negated = {f for f in FLAGS if ctl._holds(ctl.robots[0][i], Condition(f, negated=True), obs[i])}
        assert negated == set(FLAGS) - expected
    # a hole behind is no hole met, and an object ahead of a robot on reflective floor has been pushed
    env.core.place(np.array([[[T.gap_x + T.gap + R - 0.01, 1.0], [T.band_x + 0.1, obj[1]], *xy[2:]]]),
                   np.zeros((1, 6)), np.array([[[T.band_x + 0.1 + R + T.object_diameter / 2 + 0.05, obj[1]],
                                                [T.band_x - 0.1, 1.5]]]))
    obs = env.core.observe()[0]
    assert obs[0, 1] == HOLE and obs[1, 19 + 4 * 24] == 1
    for i in (0, 1):
        assert not any(ctl._holds(ctl.robots[0][i], Condition(f), obs[i]) for f in FLAGS), i


def test_on_the_assembly_env_the_conditions_are_unchanged():
    env = swarmenv.batched_env("assembly", robots=2)
    env.reset(seed=0)
    c = env.config.arena / 2
    env.core.io.place(np.array([[[c, c], [c - 0.5, c]]]), np.zeros((1, 2)), np.zeros((1, 0, 2)),
                      np.zeros((1, 0)))
    env.core._pull()
    obs = env.core.observe()
    ctl = ScriptController(env.config, [STOP, STOP])
    assert ctl.act(obs).shape == (1, 2, 13) and ctl.terrain is None
    on_patch = {f for f in FLAGS if ctl._holds(ctl.robots[0][0], Condition(f), obs[0, 0])}
    assert on_patch == {"hole-detected"}
    assert not any(ctl._holds(ctl.robots[0][1], Condition(f), obs[0, 1]) for f in FLAGS)


# ------------------------------------------------------------------------- behaviours
def test_retreat_without_a_time_backs_off_the_reflective_floor_and_no_further():
    start = T.bridge_x - 0.07
    env, ctl = _placed([(start, 0.5), (3.0, 1.0)], np.zeros(2), [parse("Retreat(); StopExecution();")] * 2)
    took = _run(env, ctl, lambda: ctl.robots[0][0].pc == 1, 10.0)
    g = env.core.observe()[0, 0, :4]
    assert not (g == REFLECTIVE).any() and not env.core.fallen.any()
    x = env.core.pos[0, 0, 0]
    edge = T.bridge_x - T.reflective_before - R  # its front sensor has just left the reflective floor
    assert edge - 0.015 < x < edge and abs(env.core.pos[0, 0, 1] - 0.5) < 0.02, x
    assert took == pytest.approx((start - x) / SPEC.cruise_speed, abs=0.3)
    assert ctl.robots[0][1].pc == 1  # off reflective floor already: it ended at once
    np.testing.assert_allclose(env.core.pos[0, 1], [3.0, 1.0], atol=1e-3)


@pytest.mark.parametrize(("y", "cue", "pipe", "toward"), [
    (0.35, "right-bridge-cue-detected", RIGHT_PIPE, 1.0),
    (0.9, "right-bridge-cue-detected", RIGHT_PIPE, 1.0),  # head-on at its bar code
    (1.62, "left-bridge-cue-detected", LEFT_PIPE, -1.0),
])
def test_phototaxis_stops_at_a_cue_centred_where_a_pair_straddles_the_pipes(y, cue, pipe, toward):
    # met at the bridged hole's reflective floor far off the bridge, the robot follows the
    # hole's edge to the bar codes; it ends at its code's middle, shifted toward the other pipe
    env, ctl = _placed([(1.5, y)], [0.1], [parse("Phototaxis(); StopExecution();")])
    _run(env, ctl, lambda: ctl.robots[0][0].pc == 1, 90.0)
    robot = ctl.robots[0][0]
    assert robot.flags == {cue} and not env.core.fallen.any()
    assert env.core.pos[0, 0, 1] == pytest.approx(pipe + toward * PAIR_OFF, abs=0.02)
    assert T.bridge_x - T.barcode_length - R < env.core.pos[0, 0, 0] < T.bridge_x - R + 0.01
    assert abs(_light_bearing(env, 0)) < 0.05  # facing the light, the pair will go straight


def test_a_robot_hemmed_in_at_the_edge_gives_it_up_rests_and_comes_back():
    # two robots standing at the bridged hole's edge turn the searcher back both ways: after
    # edge_patience such turns it backs away from the light, rests, and phototaxis brings it
    # back toward the edge (a crowd no longer jams the bridge)
    env, ctl = _placed([(1.86, 0.5), (1.88, 0.3), (1.88, 0.72)], [0.0, 0.0, 0.0],
                       [parse("Phototaxis(); StopExecution();"), STOP, STOP])
    ctl.reset(1)
    w = ctl.robots[0][0].ts
    _run(env, ctl, lambda: w.phase == "away", 20.0)
    assert w.mode == "giveway" and w.bumps == 2.0
    x0 = env.core.pos[0, 0, 0]
    _run(env, ctl, lambda: w.phase == "rest", 15.0)
    assert x0 - env.core.pos[0, 0, 0] >= 0.3 - 1e-9  # leave_distance's least
    x1 = env.core.pos[0, 0, 0]
    _run(env, ctl, lambda: w.mode == "go", 45.0)  # rest_time's most
    assert env.core.pos[0, 0, 0] == x1  # it rested
    _run(env, ctl, lambda: env.core.pos[0, 0, 0] > x1 + 0.3, 10.0)  # and phototaxis brings it back
    assert not env.core.fallen.any()


def test_phototaxis_held_up_by_robots_gives_way_and_held_up_by_a_wall_ends():
    # a row of robots across the arena, too close together to pass between
    row = [(1.16, 0.1 + 0.19 * k) for k in range(10)]
    env, ctl = _placed([(1.0, 0.52), *row], [0.0] * 11, [parse("Phototaxis(); StopExecution();")])
    ctl.reset(1)
    w = ctl.robots[0][0].ts
    held = _run(env, ctl, lambda: w.mode == "giveway", 120.0)
    assert held >= 15.0  # jam_time
    # a wall is no crowd: at the arena's end, phototaxis ends, the obstacle met, no condition set
    env, ctl = _placed([(7.8, 1.0)], [0.0], [parse("Phototaxis(); StopExecution();")])
    ctl.reset(1)
    robot = ctl.robots[0][0]
    held = _run(env, ctl, lambda: robot.pc == 1, 120.0)
    assert held >= 15.0 and robot.flags == set() and robot.ts.mode == "go"


def test_a_huddle_of_random_walks_on_the_band_gets_off_it():
    # four robots touching on the reflective band: each one's way off (away from the light)
    # is blocked by another, so some go along the band first; none stays on it
    x, y, d = T.band_x + T.band / 2, 0.5, 2 * R + 0.004
    xy = [(x, y), (x + d, y), (x, y + d), (x + d, y + d)]
    env, ctl = _placed(xy, [0.0, 1.6, -1.6, 3.1], [parse("RandomWalk();")] * 4)
    ctl.reset(1)
    on_band = lambda: (np.abs(env.core.pos[0, :, 0] - x - d / 2) < T.band / 2 + R).any()  # noqa: E731
    assert on_band()
    _run(env, ctl, lambda: not on_band(), 60.0)


def test_phototaxis_stops_at_the_gap_facing_the_light():
    env, ctl = _placed([(3.5, 0.4)], [-0.3], [parse("Phototaxis(); StopExecution();")])
    _run(env, ctl, lambda: ctl.robots[0][0].pc == 1, 30.0)
    assert ctl.robots[0][0].flags == {"hole-detected"} and not env.core.fallen.any()
    assert T.gap_x - R - 0.02 < env.core.pos[0, 0, 0] < T.gap_x - R + 0.01
    assert abs(_light_bearing(env, 0)) < 0.05


def test_notify_ends_the_wait_of_the_robot_it_grips():
    xy, ang = poses(line(2), 2, (3.0, 1.0), 0.0)
    waiter = parse("ReceiveRuleID(); StopExecution();")
    env, ctl = _placed(xy, ang, [waiter, parse("Notify(); StopExecution();")])
    _gripped(env, ctl, line(2))
    took = _run(env, ctl, lambda: ctl.robots[0][0].pc == 1, 20.0)
    assert took == pytest.approx(5 / 0.8, abs=0.25)  # one 5-bit symbol at 0.8 bit/s
    assert ctl.robots[0][0].rule_id is None and ctl.robots[0][1].pc == 1
    # a robot connected to nobody has nobody to hear from: its ReceiveRuleID() ends at once
    env, ctl = _placed([(3.0, 1.0)], [0.0], [waiter])
    ctl.act(env.core.observe())
    assert ctl.robots[0][0].pc == 1 and ctl.robots[0][0].rule_id is None


def test_a_robot_waiting_for_good_with_none_gripping_it_lets_go_after_its_patience():
    """Two lines of two at the gap wait for each other's robots for good: the newest member of
    each lets go after ``hold_patience`` (in OpenConnSlot or ReceiveRuleID); one a robot grips holds on."""
    from swarmenv.swarmorph.on_terrain import TerrainBehaviour

    patient = TerrainBehaviour(hold_patience=5.0)
    xy, ang = poses(line(3), 3, (3.0, 1.0), 0.0)
    seed = parse("ReceiveRuleID(); StopExecution();")
    for waits in ("OpenConnSlot(back);", "ReceiveRuleID();"):
        env, ctl = _placed(xy[:2], ang[:2], [seed, parse(waits + " StopExecution();")])
        ctl = ScriptController(env.config, ctl.scripts, behaviour=patient)
        _gripped(env, ctl, line(2))
        took = _run(env, ctl, lambda c=ctl: c.robots[0][1].pc == 1, 20.0)
        assert took == pytest.approx(5.0, abs=0.15), waits
        assert not ctl.robots[0][1].gripper and ctl.robots[0][1].rule_id is None
        _run(env, ctl, lambda e=env, c=ctl: not e.core.graph() and c.robots[0][0].pc == 1, 1.0)
        assert ctl.robots[0][0].rule_id is None  # its partner gone, the seed's wait ends too
    # the middle of a line of three, gripped by the tail, holds on however long it waits
    hold = parse("StopExecution();")
    env, ctl = _placed(xy, ang, [seed, parse("ReceiveRuleID(); StopExecution();"), hold])
    ctl = ScriptController(env.config, ctl.scripts, behaviour=patient)
    _gripped(env, ctl, line(3))
    obs = env.core.observe()
    for _ in range(100):
        obs, *_ = env.step(ctl.act(obs))
    assert ctl.robots[0][1].pc == 0 and len(env.core.graph()) == 2


def test_an_entity_waits_for_its_seed_then_drives_as_one_toward_the_light():
    grips = pair("left")
    xy, ang = poses(grips, 2, (3.0, 0.6), 0.3)
    go = parse("Phototaxis(); StopExecution();")
    env, ctl = _placed(xy, ang, [parse("OpenConnSlot(back); StopExecution();"), go])
    _gripped(env, ctl, grips)
    obs = env.core.observe()
    for _ in range(30):  # the robot it grips shows a structure's red: it waits
        act = ctl.act(obs)
        obs, *_ = env.step(act)
        assert (act[0, 1, 0:2] == 0).all()
    np.testing.assert_allclose(env.core.pos[0, :2], xy, atol=0.005)
    env, ctl = _placed(xy, ang, [go, go])
    _gripped(env, ctl, grips)
    obs = env.core.observe()
    start = env.core.pos[0, :2].copy()
    for _ in range(50):
        act = ctl.act(obs)
        obs, *_ = env.step(act)
    for i in (0, 1):  # tracks turned to the light's bearing, whatever the robot's heading
        assert act[0, i, 13] == pytest.approx(_light_bearing(env, i), abs=0.02)
        assert act[0, i, 0] == act[0, i, 1] == pytest.approx(SPEC.cruise_speed / SPEC.max_speed)
    moved = env.core.pos[0, :2] - start
    light = np.array([9.0, 1.0]) - start.mean(0)
    assert np.linalg.norm(moved, axis=1) == pytest.approx(0.48, abs=0.04)
    assert (moved @ light / np.linalg.norm(light) > 0.46).all()  # toward the light, both
    assert abs(env.core.angle[0, 0] - ang[0]) < 0.03 and env.core.graph() == [[1, 0, "left"]]


# ------------------------------------------------------------------------- the scenario
LINE4 = parse_shape("robots 4\n1 0 back\n2 1 back\n3 2 back\n", "line of four")


def test_four_robots_at_the_gap_build_a_line_and_cross_it():
    script = load_script("three-task")
    xy = [(3.62, 1.02), (3.2, 0.7), (3.0, 1.3), (2.7, 1.0)]
    env, ctl = _placed(xy, [0.0, 0.2, -0.2, 0.0], [script] * 4)
    formed = []

    def across() -> bool:
        if matches(env.core.graph(), LINE4):
            formed.append(True)
        return bool((env.core.pos[0, :, 0] > T.gap_x + T.gap + R).all() and not env.core.graph())

    took = _run(env, ctl, across, 400.0)
    assert formed and not env.core.fallen.any(), env.core.graph()
    assert took < 400


def test_the_three_task_script_is_in_the_library_and_round_trips():
    assert TERRAIN_SCRIPTS == ("three-task",) and "three-task" not in SCRIPTS
    program = load_script("three-task")
    assert parse(format(program)) == program and decode(encode(program)) == program
    assert script_target("three-task") is None


@pytest.mark.slow
def test_the_three_task_script_solves_the_basic_arena():
    # seeded: the four robots cross the bridge in pairs and the gap as a line of four, and
    # push both objects within the paper's 6000 s
    result = run_scenario(robots=4, arena="basic", seed=0, seconds=6000)
    assert result.pushed == 2 and result.casualties == 0, result
    assert len(result.times) == 2 and 0 < result.times[0] <= result.times[1] <= 6000


def test_the_command_prints_json_and_writes_a_gif(tmp_path):
    gif = tmp_path / "run.gif"
    out = subprocess.run([sys.executable, "-m", "swarmenv.terrain", "run", "--seed", "1", "--time", "20",
                          "--render", str(gif), "--json"], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert {"pushed": 0, "times": [], "casualties": 0, "robots": 4}.items() <= result.items()
    assert result["seconds"] == 20.0 and result["objects"] == 2
    assert gif.read_bytes()[:3] == b"GIF"


@pytest.mark.parametrize(("args", "words"), [
    (["--arena", "huge"], "invalid choice: 'huge'"),
    (["--robots", "0"], "'0' is not a number of robots: a whole number, at least 1"),
    (["--robots", "two"], "'two' is not a number of robots"),
    (["--time", "-5"], "'-5' is not a time in seconds: a non-negative, finite number"),
    (["--time", "inf"], "'inf' is not a time in seconds"),
    (["--seed", "-1"], "'-1' is not a seed"),
    (["--render", "run.png"], "'run.png' is not a video file name"),
    (["--arena", "scalable", "--robots", "15"], "multiple of 10 robots"),
    (["--robots", "300"], "no room for 300 robots"),
    ([], None),
])
def test_every_bad_command_line_value_is_one_line_and_exit_2(args, words, capsys):
    from swarmenv.terrain.__main__ import main

    try:
        code = main(["run", *args] if words else [])
    except SystemExit as exc:  # what argparse does with a bad value
        code = exc.code
    out = capsys.readouterr()
    assert code == 2 and out.out == ""
    assert out.err.count("\n") == 1 and out.err.startswith("error: ") and (words or "required") in out.err


@pytest.mark.parametrize(("field", "value"), [
    ("edge_speed", -0.1), ("yield_time", math.nan), ("leave_distance", (0.5, 0.1)),
    ("rest_time", (-1.0, 2.0)), ("leave_distance", 0.3),
])
def test_a_bad_behaviour_number_names_its_field(field, value):
    from swarmenv.swarmorph.on_terrain import TerrainBehaviour
    with pytest.raises(ValueError, match=f"TerrainBehaviour.{field}"):
        TerrainBehaviour(**{field: value})
