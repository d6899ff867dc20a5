"""SWARMORPH scripts run on simulated s-bots: the interpreter's code, morphologies that form, the command."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from swarmenv.swarmorph import load_script, parse, script_target
from swarmenv.swarmorph.interpreter import compile_program, frame
from swarmenv.swarmorph.symbols import decode
from swarmenv.swarmorph.trial import run_trial


def test_compiled_code_branches_and_jumps_where_the_script_says():
    code = compile_program(parse('Label: "top"\nRandomWalk();\nif hole-detected then\n  StopExecution();\n'
                                 'else if receivedruleid = 2 then\n  Notify();\nelse\n  Jump(top);\nend\n'
                                 'Disconnect();\n'))
    kinds = [op[0] if op[0] != "do" else op[1].name for op in code]
    assert kinds == ["RandomWalk", "unless", "StopExecution", "jump", "unless", "Notify", "jump", "jump",
                     "Disconnect"]
    assert code[1][2] == 4 and code[3][1] == 8  # false: the next test; done: after the if
    assert code[4][2] == 7 and code[6][1] == 8
    assert code[7][1] == 0  # Jump(top) goes back to the start


@pytest.mark.parametrize("name", ["line-replicator", "triangle-replicator", "step-replicator"])
def test_a_sent_script_is_framed_symbols_that_decode_to_it(name: str):
    program = load_script(name)
    symbols = frame(program)
    assert 32 * symbols[0] + symbols[1] == len(symbols) - 2
    assert decode(symbols[2:]) == program


# robots in the arena (the paper used 6 to 11) and the time limit of each trial
RULE_BASED = [("line", 6, 600), ("horseshoe", 8, 600), ("shovel", 10, 600), ("square", 11, 900)]


@pytest.mark.parametrize(("name", "robots", "seconds"), RULE_BASED)
def test_rule_based_morphologies_form_in_three_seeded_trials(name: str, robots: int, seconds: int):
    # the rate over 20 trials is an experiment (below, marked slow); these seeds formed when
    # it was measured, so a script that stops forming fails here too
    target = script_target(name)
    for s in range(3):
        t = run_trial(load_script(name), robots, target, seed=s, seconds=seconds, until_copies=1)
        assert t.formed and t.copies == 1 and 0 < t.seconds <= seconds, (s, t.graph)


@pytest.mark.slow
@pytest.mark.parametrize(("name", "robots", "seconds"), RULE_BASED)
def test_rule_based_morphologies_form_in_at_least_18_of_20_seeded_trials(name: str, robots: int,
                                                                          seconds: int):
    target = script_target(name)
    trials = [run_trial(load_script(name), robots, target, seed=s, seconds=seconds) for s in range(20)]
    assert sum(t.formed for t in trials) >= 18, [t.graph for t in trials if not t.formed]
    for t in trials:
        if t.formed:
            assert t.copies >= 1 and 0 < t.seconds <= seconds


def test_the_command_reports_json_and_refuses_bad_scripts(tmp_path):
    out = subprocess.run([sys.executable, "-m", "swarmenv.swarmorph", "run", "line", "--robots", "6",
                          "--time", "40", "--json", "--render", str(tmp_path / "line.gif")],
                         capture_output=True, text=True, timeout=300)
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert out.returncode == (0 if result["formed"] else 1)
    assert {"formed", "seconds", "copies", "graph"} <= set(result) and result["bad_frames"] == 0
    assert all(len(edge) == 3 for edge in result["graph"])
    assert (tmp_path / "line.gif").read_bytes()[:3] == b"GIF"
    bad = tmp_path / "bad.swarmorph"
    bad.write_text("RandomWalk();\nif hole-detected then\n  OpenConnSlot(backk);\nend\n")
    err = subprocess.run([sys.executable, "-m", "swarmenv.swarmorph", "run", str(bad)],
                         capture_output=True, text=True, timeout=120)
    assert err.returncode == 2 and f"{bad}:3:16:" in err.stderr and "Traceback" not in err.stderr
    unknown = subprocess.run([sys.executable, "-m", "swarmenv.swarmorph", "run", "spiral"],
                             capture_output=True, text=True, timeout=120)
    assert unknown.returncode == 2 and "valid names: line" in unknown.stderr


@pytest.mark.parametrize(("args", "words"), [
    (["--time", "inf"], "'inf' is not a time in seconds: a positive, finite number"),
    (["--time", "1e400"], "'1e400' is not a time in seconds"),
    (["--time", "-5"], "'-5' is not a time in seconds"),
    (["--time", "nan"], "'nan' is not a time in seconds"),
    (["--robots", "0"], "'0' is not a number of robots: a whole number, at least 1"),
    (["--robots", "2.5"], "'2.5' is not a number of robots"),
    (["--robots", "300"], "no room for 300 robots"),
    (["--seed", "-1"], "'-1' is not a seed: a whole number, at least 0"),
    (["--bandwidth", "fast"], "'fast' is not a bandwidth in bits/s: a positive, finite number or 'instant'"),
    (["--bandwidth", "0"], "'0' is not a bandwidth"),
    (["--arena", "inf"], "'inf' is not an arena side in metres"),
    (["--arena", "1"], "1 m is too small"),
    (["--render", "line.png"], "'line.png' is not a video file name: it must end in .gif or .mp4"),
    ([], "the following arguments are required: script"),
])
def test_every_bad_command_line_value_is_one_line_and_exit_2(args, words, capsys):
    from swarmenv.swarmorph.__main__ import main

    argv = ["run", "line", *args] if args else ["run"]
    try:
        code = main(argv)
    except SystemExit as exc:  # what argparse does with a bad value
        code = exc.code
    out = capsys.readouterr()
    assert code == 2 and out.out == ""
    assert out.err.count("\n") == 1 and out.err.startswith("error: ") and words in out.err, out.err


def test_an_infinite_time_is_refused_without_a_traceback():
    err = subprocess.run([sys.executable, "-m", "swarmenv.swarmorph", "run", "line", "--time", "inf"],
                         capture_output=True, text=True, timeout=120)
    assert err.returncode == 2 and "Traceback" not in err.stderr
    assert err.stderr.splitlines() == [err.stderr.strip()] and "'inf'" in err.stderr
    for bad in (math.inf, math.nan, -1.0, 0):
        with pytest.raises(ValueError, match="seconds must be a positive, finite number"):
            run_trial(load_script("line"), 3, None, seconds=bad)
    with pytest.raises(ValueError, match="robots must be a whole number, at least 1; got 0"):
        run_trial(load_script("line"), 0, None)


def _placed(scripts, offsets, until, bandwidth=0.8, seconds=300.0):
    """Robots placed at ``offsets`` (x, y from the arena's centre, all facing +x) run their
    scripts until ``until(env, controller)``; returns env, controller and the seconds it took."""
    import numpy as np

    import swarmenv
    from swarmenv.swarmorph.interpreter import ScriptController

    steps = round(seconds * 10)
    env = swarmenv.batched_env("assembly", robots=len(scripts), bandwidth=bandwidth, lifetime=steps)
    env.reset(seed=0)
    xy = env.config.arena / 2 + np.array([offsets], dtype=float)
    env.core.io.place(xy, np.zeros((1, len(scripts))), np.zeros((1, 0, 2)), np.zeros((1, 0)))
    env.core._pull()
    obs = env.core.observe()
    controller = ScriptController(env.config, scripts, seed=0)
    for t in range(steps):
        obs, *_ = env.step(controller.act(obs))
        if until(env, controller):
            return env, controller, (t + 1) * env.config.dt
    raise AssertionError(f"not done in {seconds:g} s: {env.core.graph()}")


def _line_in_place(bandwidth):
    """Seconds until the line stands, with its robots placed behind the patch in a row."""
    from swarmenv.swarmorph.shape import matches

    target = script_target("line")
    *_, seconds = _placed([load_script("line")] * 3, [(0, 0), (-0.25, 0), (-0.5, 0)],
                          lambda env, _: matches(env.core.graph(), target), bandwidth)
    return seconds


def test_bandwidth_delays_the_line_by_the_time_its_rule_id_needs():
    instant, slow = _line_in_place(None), _line_in_place(0.8)
    # the third robot can only connect once rule 1 (one 5-bit symbol) reached the second:
    # 5 / 0.8 = 6.25 s on the critical path
    assert slow - instant == pytest.approx(5 / 0.8, abs=1.0), (instant, slow)


REPLICATORS = [("lines-of-three", 3.0), ("mini-squares", 3.0), ("triangle-replicator", 4.0)]


def _replicator_scripts(name: str):
    from swarmenv.swarmorph.trial import team_scripts

    # the communicated replicator: only robot 0 knows the script, the others only receive
    return team_scripts(name, 12)


@pytest.mark.parametrize(("name", "arena"), REPLICATORS)
def test_replicators_make_two_copies_with_12_robots_in_two_seeded_trials(name: str, arena: float):
    for s in range(2):
        t = run_trial(_replicator_scripts(name), 12, script_target(name), seed=s, seconds=900, arena=arena,
                      until_copies=2)
        assert t.formed and t.copies >= 2, (s, t.copies, t.graph)


@pytest.mark.slow
@pytest.mark.parametrize(("name", "arena"), REPLICATORS)
def test_replicators_make_two_copies_with_12_robots(name: str, arena: float):
    scripts = _replicator_scripts(name)
    trials = [run_trial(scripts, 12, script_target(name), seed=s, seconds=900, arena=arena) for s in range(5)]
    assert all(t.formed for t in trials), [t.graph for t in trials]
    assert sum(t.copies >= 2 for t in trials) >= 3, [t.copies for t in trials]


def test_a_frame_that_is_no_script_is_dropped_and_the_receiver_goes_on_listening():
    # rule ids 0, 1, 21 read as a frame: length 0*32 + 1, then symbol 21 ("end"), no script
    seed = parse("OpenConnSlot(back); SendRuleID(0); SendRuleID(1); SendRuleID(21);"
                 "SendScript(OpenConnSlot(left);); StopExecution();")
    sent = parse("OpenConnSlot(left);")
    receiver = load_script("receive-and-execute")
    env, controller, _ = _placed([seed, receiver], [(0, 0), (-0.25, 0)],
                                 lambda _, c: c.robots[0][1].program == sent)
    assert controller.infos()["bad_frames"].tolist() == [1]
    assert env.core.graph() == [[1, 0, "back"]]
    green = 2
    assert env.core.bots[0].leds[1, 2] == green  # the left slot (sector 2) of the script it got


def test_what_a_robot_was_sent_and_never_read_dies_with_the_connection():
    # robot 1 grips robot 0, is sent rule 6 while it notifies (and so reads nothing), lets go,
    # backs off, grips robot 2 and reads what robot 2 sends: 9, not the 6 of the old link
    sender = parse("OpenConnSlot(back); SendRuleID(6); StopExecution();")
    reader = parse("Connect(); Notify(); Notify(); Notify(); Disconnect(); Retreat(3s);"
                   "Connect(); ReceiveRuleID(); StopExecution();")
    other = parse("OpenConnSlot(back); SendRuleID(9); StopExecution();")
    links = []

    def read(env, controller):
        links.append(int(env.core.bots[0].gripping[1]))
        return controller.robots[0][1].rule_id is not None

    env, controller, _ = _placed([sender, reader, other], [(0, 0), (-0.25, 0), (-0.3, 0.4)], read)
    assert links[0] == -1 and 0 in links and links[-1] == 2  # it was connected to 0, then to 2
    assert controller.robots[0][1].rule_id == 9
    assert env.core.graph() == [[1, 2, "back"]]
