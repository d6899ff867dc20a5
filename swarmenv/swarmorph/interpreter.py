"""The SWARMORPH-script interpreter as a controller: each robot runs its own program (assembly, terrain)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from swarmenv.envs.assembly.config import SBotSwarmConfig
from swarmenv.envs.terrain.config import TerrainEnvConfig
from swarmenv.swarmorph import fast
from swarmenv.swarmorph.errors import SymbolError
from swarmenv.swarmorph.on_terrain import OnTerrain, TerrainBehaviour
from swarmenv.swarmorph.program import SLOTS, Command, Condition, If, Jump, Label, Program
from swarmenv.swarmorph.state import ARG, DRAWS, KEY, OP, RobotStore, RobotView
from swarmenv.swarmorph.symbols import decode, encode

__all__ = ["ScriptController", "compile_program"]

RED, GREEN, BLUE = 1, 2, 3


def _lit(cam: np.ndarray, colour: int, first: bool = False) -> np.ndarray:
    """Points ``[m, 2]`` in the robot's frame of the camera entries ``[k, 4]`` lit in
    ``colour``, closest first (only the closest with ``first``)."""
    hit = np.flatnonzero((cam[:, 0] > 0) & (cam[:, 3] == colour))
    if first:
        hit = hit[:1]
    return np.array([[r * math.cos(b), r * math.sin(b)] for _, r, b, _ in cam[hit]]).reshape(-1, 2)


def _norm(v: np.ndarray) -> float:
    """Length of a point ``[2]``, as the compiled steps compute it (``np.linalg.norm`` may
    round its dot product otherwise)."""
    return math.sqrt(float(v[0]) * float(v[0]) + float(v[1]) * float(v[1]))


def _norms(v: np.ndarray) -> np.ndarray:
    """Lengths of points ``[m, 2]``, as :func:`_norm`."""
    return np.sqrt(v[:, 0] * v[:, 0] + v[:, 1] * v[:, 1])


def compile_program(program: Program) -> list[tuple]:
    """Flat code: ``("do", Command)``, ``("jump", pc)``, ``("unless", Condition, pc)`` (jump
    when the condition is false); labels resolve to the index of what follows them."""
    code: list[tuple] = []
    labels: dict[str, int] = {}
    jumps: list[int] = []

    def emit(body) -> None:
        for stmt in body:
            if isinstance(stmt, Command):
                code.append(("do", stmt))
            elif isinstance(stmt, Label):
                labels[stmt.name] = len(code)
            elif isinstance(stmt, Jump):
                jumps.append(len(code))
                code.append(("jump", stmt.name))
            elif isinstance(stmt, If):
                ends = []
                for cond, branch in stmt.branches:
                    test = len(code)
                    code.append(("unless", cond, None))
                    emit(branch)
                    ends.append(len(code))
                    code.append(("jump", None))
                    code[test] = ("unless", cond, len(code))
                emit(stmt.orelse)
                for e in ends:
                    code[e] = ("jump", len(code))

    emit(program.body)
    for j in jumps:
        code[j] = ("jump", labels[code[j][1]])
    return code


def frame(program: Program) -> list[int]:
    """A script as it travels: its length in two symbols, then its symbols."""
    symbols = list(encode(program))
    if len(symbols) >= 32 * 32:
        raise ValueError(f"a script of {len(symbols)} symbols is too long to send (at most 1023)")
    return [len(symbols) // 32, len(symbols) % 32, *symbols]


_OPS = {"Phototaxis": fast.OP_PHOTOTAXIS, "RandomWalk": fast.OP_RANDOM_WALK,
        "OpenConnSlot": fast.OP_OPEN_SLOT, "ReceiveRuleID": fast.OP_RECEIVE_RULE,
        "Connect": fast.OP_CONNECT, "SearchForConnSlot": fast.OP_CONNECT}
"""Instructions the compiled steps know (``swarmenv.swarmorph.fast``)."""
_SENDS = ("SendRuleID", "SendScript", "Notify")
"""Instructions that send a message: the compiled steps wait out its last symbols."""


class ScriptController:
    """Runs SWARMORPH scripts on the ``assembly`` env, ``act(obs[B, R, O]) -> actions[B, R, 13]``,
    or on a terrain env (its config is a ``TerrainEnvConfig``), ``actions[B, R, 14]``.

    Each robot has its own program, program counter and behaviour state; the low-level
    behaviours (random walk, phototaxis, approach and grip a slot, retreat) are written
    once here and serve every script. Scripts and rule ids travel as symbols over the env's
    bandwidth-limited links; received scripts are data run by the same interpreter.
    Connection slots are green LEDs at the slot's sector, robots in a structure are red,
    free robots blue. ``scripts`` is one program for every robot or one per robot.

    A received frame that is no script (a wrong length, symbols that decode to nothing) is
    dropped and the robot goes on listening; :meth:`infos` counts such frames per world.

    A ``Notify()`` reaches the robot the notifier grips; it ends that robot's wait in
    ``ReceiveRuleID()`` (``receivedruleid`` keeps its value) or, on the terrain, its
    ``Phototaxis()`` in an entity. Notifications not yet taken are dropped once no robot
    grips it. On the terrain, ``Phototaxis()``, ``RandomWalk()`` and ``Retreat`` are those of
    :mod:`swarmenv.swarmorph.on_terrain` (``behaviour`` holds their numbers), the
    conditions read the terrain's ground codes and object sensor, ``Connect()`` gives up
    once no slot has been in view for ``behaviour.connect_patience`` seconds, a lone robot's
    ``OpenConnSlot()`` gives up after ``behaviour.slot_patience`` seconds,
    ``ReceiveRuleID()`` by a robot connected to nobody ends at once, ``receivedruleid`` unset,
    and a robot that grips another and that nobody grips lets go after waiting
    ``behaviour.hold_patience`` seconds in either.
    """

    def __init__(self, config: SBotSwarmConfig, scripts: Program | Sequence[Program], seed: int = 0,
                 retreat: float = 5.0, wait: float = 15.0,
                 behaviour: TerrainBehaviour | None = None, compiled: bool = True) -> None:
        self.config, self.seed, self.default_retreat, self.wait = config, seed, retreat, wait
        self.compiled = compiled
        """On the terrain, run free robots' walks with :mod:`swarmenv.swarmorph.fast` (the same bits)."""
        n = config.n_robots
        self.scripts = [scripts] * n if isinstance(scripts, Program) else list(scripts)
        if len(self.scripts) != n:
            raise ValueError(f"got {len(self.scripts)} scripts for {n} robots")
        k = config.camera_seen
        self._cam = slice(14, 14 + 4 * k)
        self._grip = 14 + 4 * k
        self.terrain = (OnTerrain(self, behaviour or TerrainBehaviour())
                        if isinstance(config, TerrainEnvConfig) else None)
        self.action_size = 14 if self.terrain is not None else 13
        if self.terrain is not None:
            self._kernel = fast.params(config.dt, config.bot, self.terrain.p, self.terrain.obj, wait)
        self.robots: list[list[RobotView]] | None = None
        self._obs64: np.ndarray | None = None

    def reset(self, n_worlds: int) -> None:
        """Every robot starts its script anew."""
        self.rngs = [np.random.default_rng(s) for s in np.random.SeedSequence(self.seed).spawn(n_worlds)]
        self.store = RobotStore(n_worlds, self.config.n_robots, BLUE)
        codes = [compile_program(p) for p in self.scripts]
        self.robots = [[RobotView(self.store, b, i, p, list(c))
                        for i, (p, c) in enumerate(zip(self.scripts, codes, strict=True))]
                       for b in range(n_worlds)]
        for b, world in enumerate(self.robots):
            # on the terrain each robot draws from its own stream (fast.uniform), so that the
            # compiled steps and Python's draw alike whichever of them steps it
            keys = np.random.SeedSequence(self.seed, spawn_key=(b, 1)).generate_state(len(world), np.uint64)
            self.store.ints[b, :, KEY] = keys.view(np.int64)
            self.store.ints[b, :, DRAWS] = 0
            for robot in world:
                robot._n[OP] = self._op(robot)
        self.bad_frames = np.zeros(n_worlds, dtype=np.int64)

    def infos(self) -> dict[str, np.ndarray]:
        """Per-world counts since the last reset: ``bad_frames``, received frames that
        decoded to no script and were dropped."""
        if self.robots is None:
            return {"bad_frames": np.zeros(0, dtype=np.int64)}
        return {"bad_frames": self.bad_frames.copy()}

    def act(self, obs: np.ndarray) -> np.ndarray:
        if self.robots is None or len(self.robots) != obs.shape[0]:
            self.reset(obs.shape[0])
        if obs.shape[-1] != self.config.obs_size:
            raise ValueError(f"observations of {obs.shape[-1]} values, but the config's env gives "
                             f"{self.config.obs_size}")
        if self.terrain is not None:
            # in double precision, as the compiled steps compute: a float32 row would make the
            # Python steps' geometry float32 (NumPy's promotion), 1e-7 apart from theirs (into
            # a buffer of our own: a fresh one each step costs the page faults of a megabyte)
            if self._obs64 is None or self._obs64.shape != obs.shape:
                self._obs64 = np.empty(obs.shape)
            np.copyto(self._obs64, obs)
            obs = self._obs64
        out = np.zeros((*obs.shape[:2], self.action_size))
        out[..., 11:13] = -1.0
        if self.terrain is not None and self.compiled:
            todo = zip(*np.nonzero(~self._compiled_steps(obs, out)), strict=True)
        else:
            todo = ((b, i) for b in range(obs.shape[0]) for i in range(obs.shape[1]))
        store = self.store
        for b, i in todo:
            robot = self.robots[b][i]
            out[b, i] = self._step(robot, obs[b, i], self.rngs[b], b)
            store.inbox[b, i] = len(robot.inbox)
            robot._n[OP] = self._op(robot)
        return out

    def _compiled_steps(self, obs: np.ndarray, out: np.ndarray) -> np.ndarray:
        """The steps :mod:`swarmenv.swarmorph.fast` takes; which robots ``[B, R]`` it stepped."""
        handled = np.zeros(obs.shape[:2], dtype=bool)
        s = self.store
        fast.kernel_steps(obs, s.floats, s.ints, s.leds, s.ground, s.inbox, self._cam.start,
                          self.config.camera_seen, self._grip, self._kernel, out, handled)
        return handled

    @staticmethod
    def _op(robot: RobotView) -> int:
        """What the kernel makes of the instruction at the robot's program counter (a timed
        ``Retreat``'s seconds into the robot's ``ARG``)."""
        if robot.pc >= len(robot.code) or robot.code[robot.pc][0] != "do":
            return fast.OP_OTHER
        cmd = robot.code[robot.pc][1]
        if cmd.name in _SENDS:
            return fast.OP_OTHER if robot.fresh or robot.queue else fast.OP_SENT
        if cmd.name == "Retreat":
            if not cmd.args:
                return fast.OP_RETREAT
            robot._f[ARG] = cmd.args[0]
            return fast.OP_RETREAT_TIMED
        return _OPS.get(cmd.name, fast.OP_OTHER)

    # ------------------------------------------------------------ the program
    def _step(self, robot: RobotView, o: np.ndarray, rng: np.random.Generator, world: int) -> np.ndarray:
        action = np.zeros(self.action_size)
        action[11:13] = -1.0
        if o[self._grip + 1] <= 0:
            robot.notes = 0  # nobody grips me: no notification pending
        elif o[self._grip + 3] > 0:  # a symbol from a robot gripping me: a notification
            robot.notes += 1
        if o[self._grip] <= 0:
            # no connection, no conversation: what the last partner sent (a rule id never
            # read, half a frame) must not be taken for the next partner's first words
            robot.inbox.clear()
        elif o[self._grip + 2] > 0:  # a symbol from the robot I grip
            robot.inbox.append(int(o[self._grip + 2]) - 1)
        for _ in range(64):  # instructions that take no time, then one behaviour step
            if robot.pc >= len(robot.code):
                break
            op = robot.code[robot.pc]
            if op[0] == "jump":
                self._goto(robot, op[1])
                continue
            if op[0] == "unless":
                self._goto(robot, robot.pc + 1 if self._holds(robot, op[1], o) else op[2])
                continue
            cmd: Command = op[1]
            done = self._do(robot, cmd, o, rng, action, world)
            if done is None:  # the behaviour goes on next step
                break
            if cmd.name == "ExecuteReceivedScript" and robot.received is not None:
                robot.program, robot.code = robot.received, compile_program(robot.received)
                self._goto(robot, 0)
                continue
            self._goto(robot, robot.pc + 1)
            if done:  # it used this step's action
                break
        action[2] = 1.0 if robot.gripper else 0.0
        action[3:11] = robot.leds
        return action

    def _goto(self, robot: RobotView, pc: int) -> None:
        robot.pc, robot.fresh, robot.timer, robot.count = pc, True, 0.0, 0
        if self.terrain is not None:
            robot.reset_walk()

    def _holds(self, robot: RobotView, cond: Condition, o: np.ndarray) -> bool:
        if cond.name == "receivedruleid":
            value = robot.rule_id == cond.value
        elif self.terrain is not None and cond.name != "conn-slot-detected":
            value = cond.name in robot.flags or self.terrain.hold(cond.name, o)
        elif cond.name == "hole-detected":
            value = "hole-detected" in robot.flags or bool(o[0:4].any())
        elif cond.name == "conn-slot-detected":
            value = "conn-slot-detected" in robot.flags or self._green(o) is not None
        else:
            value = cond.name in robot.flags
        return value != cond.negated

    def _do(self, robot: RobotView, cmd: Command, o: np.ndarray, rng, action: np.ndarray,
            world: int) -> bool | None:
        """Run one step of ``cmd``: None while it goes on, True when it finished using this
        step's action, False when it finished taking no time."""
        cfg, name = self.config, cmd.name
        first, robot.fresh = robot.fresh, False
        dt = cfg.dt
        if name in ("RandomWalk", "Phototaxis"):
            if first:
                robot.flags.clear()
                if self.terrain is None:
                    robot.leds[:] = BLUE
            if self.terrain is not None:
                walk = self.terrain.random_walk if name == "RandomWalk" else self.terrain.phototaxis
                return walk(robot, o, action)
            if o[0:4].any():
                robot.flags.add("hole-detected")
                return False
            if self._green(o) is not None:
                robot.flags.add("conn-slot-detected")
                return False
            self._wander(robot, o, rng, action, phototaxis=name == "Phototaxis")
            return None
        if name == "OpenConnSlot":
            sector = SLOTS.index(cmd.args[0]) + 1
            if first:
                robot.count = int(o[self._grip + 1])  # robots gripping me now
                robot.leds[:] = RED
                robot.leds[sector] = GREEN
            if o[self._grip + 1] > robot.count:
                robot.leds[sector] = RED
                return False
            if self.terrain is not None:  # an invitation nobody takes up lapses
                return self.terrain.slot_lapse(robot, o, action)
            return None
        if name in ("SearchForConnSlot", "Connect"):
            if o[self._grip] > 0:
                robot.leds[:] = RED
                return False
            if self.terrain is not None:
                if first:
                    robot.unseen = 0.0
                elif robot.unseen > self.terrain.p.connect_patience:
                    robot.gripper = False
                    return False  # the slot is gone: give up, unconnected
            self._approach(robot, o, rng, action)
            return None
        if name in _SENDS:
            if first:
                if name == "SendRuleID":
                    robot.queue = [int(cmd.args[0])]
                elif name == "Notify":
                    robot.queue = [0]
                else:
                    robot.queue = frame(robot.program if cmd.args[0] == "self" else cmd.args[0])
            channel = 12 if name == "Notify" else 11
            if robot.queue:
                action[channel] = robot.queue.pop(0)
                return None
            return None if o[self._grip + 4] > 0 else False  # until every bit is through
        if name == "ReceiveRuleID":
            if robot.inbox:
                robot.rule_id = robot.inbox.pop(0)
                return False
            if robot.notes > 0:  # a notification from a robot gripping me ends the wait
                robot.notes -= 1
                return False
            if self.terrain is not None and o[self._grip + 1] <= 0:
                if o[self._grip] <= 0:
                    robot.rule_id = None  # connected to nobody: there is nothing to receive
                    return False
                if self.terrain.held_too_long(robot):
                    return False
            return None
        if name == "ReceiveScript":
            if len(robot.inbox) >= 2:
                length = 32 * robot.inbox[0] + robot.inbox[1]
                if len(robot.inbox) >= 2 + length:
                    symbols = robot.inbox[2:2 + length]
                    del robot.inbox[:2 + length]
                    try:
                        robot.received = decode(symbols)
                    except SymbolError:
                        # data from another robot is no reason to stop this one, let alone
                        # the trial: drop the frame and wait for the next
                        self.bad_frames[world] += 1
                        return None
                    return False
            return None
        if name == "ExecuteReceivedScript":
            return False
        if name == "Disconnect":
            robot.gripper = False
            robot.leds[:] = BLUE
            return False
        if name == "Retreat":
            if self.terrain is not None:
                return self.terrain.retreat(robot, o, action, cmd.args[0] if cmd.args else None)
            seconds = cmd.args[0] if cmd.args else self.default_retreat
            robot.gripper = False
            robot.timer += dt
            if robot.timer > seconds:
                return False
            if max(o[6 + 3], o[6 + 4], o[6 + 5]) < 0.05:  # back off ...
                action[0:2] = -cfg.bot.cruise_speed / cfg.bot.max_speed
            else:  # ... but not into a wall: turn until the way behind is clear
                self._wheels(action, 0.0, 1.5)
            return None
        if name == "StopExecution":
            return None  # idle for good, keeping its grip and its LEDs
        raise ValueError(f"the interpreter has no behaviour for {name!r}")

    # -------------------------------------------------------------- behaviours
    def _wheels(self, action: np.ndarray, speed: float, turn: float) -> None:
        """Tracks for a forward ``speed`` (m/s) and a turn rate (rad/s)."""
        bot = self.config.bot
        half = turn * bot.wheel_base / 2
        action[0:2] = np.clip([(speed - half) / bot.max_speed, (speed + half) / bot.max_speed], -1, 1)

    def _wander(self, robot: RobotView, o: np.ndarray, rng, action: np.ndarray, phototaxis: bool) -> None:
        """Straight legs of random length and direction, turning away from obstacles."""
        cfg = self.config
        if self.terrain is not None and self.terrain.steer_clear(robot, o, action):
            return
        prox = o[6:14]
        ahead = max(prox[0], prox[1], prox[7])
        if ahead > 0.2:
            side = 1.0 if prox[7] + prox[6] >= prox[1] + prox[2] else -1.0  # away from the nearer side
            self._wheels(action, 0.0, 2.0 * side)
            robot.leg = 0.0
            return
        if phototaxis:
            bearing = math.atan2(o[5], o[4])
            self._wheels(action, cfg.bot.cruise_speed, float(np.clip(2.0 * bearing, -2, 2)))
            return
        if robot.turn != 0.0:
            step = math.copysign(cfg.dt, robot.turn)
            robot.turn = 0.0 if abs(robot.turn) <= cfg.dt else robot.turn - step
            self._wheels(action, 0.0, math.copysign(1.5, step))
            return
        if robot.leg <= 0.0:
            if self.terrain is not None:  # the robot's own stream, as the compiled steps draw
                robot.leg = fast.uniform(robot._n, 2.0, 8.0)
                robot.turn = fast.uniform(robot._n, -2.0, 2.0)
            else:
                robot.leg = float(rng.uniform(2.0, 8.0))
                robot.turn = float(rng.uniform(-2.0, 2.0))
        robot.leg -= cfg.dt
        self._wheels(action, cfg.bot.cruise_speed, 0.0)

    def _green(self, o: np.ndarray):
        """The closest green LED in view, as a point in the robot's frame, and the camera
        entries; None if none is green."""
        cam = o[self._cam].reshape(-1, 4)
        green = _lit(cam, GREEN, first=True)
        return (green[0], cam) if len(green) else None

    def _robot_ahead(self, cam: np.ndarray) -> bool:
        """Whether a robot's lit LED is in front within 5 cm of my rim: what tells a robot in
        the way from an object or a wall, which the proximity cones see too (a robot whose rim
        is 3.75 cm from mine has an LED within 4.5 cm of my rim)."""
        near = (cam[:, 0] > 0) & (cam[:, 1] < self.config.bot.radius + 0.05)
        return bool((near & (np.abs(cam[:, 2]) < math.pi / 2)).any())

    def _approach(self, robot: RobotView, o: np.ndarray, rng, action: np.ndarray) -> None:
        """Go round to the front of the closest open slot and drive into it head-on, the
        gripper closed; wander while no slot is in view."""
        seen = self._green(o)
        robot.leds[:] = BLUE
        if seen is None:
            robot.gripper = False
            robot.unseen += self.config.dt
            # the slot it went for was filled: a structure opens its next slot close by, so
            # wait a little before wandering off
            if robot.unseen > self.wait:
                self._wander(robot, o, rng, action, phototaxis=False)
            return
        robot.unseen = 0.0
        if self.terrain is not None and self.terrain.steer_clear(robot, o, action):
            robot.gripper, robot.count = False, 0
            return
        g, cam = seen
        bot = self.config.bot
        # the slot's outward direction: away from the middle of its two ring neighbours (red:
        # the slot's robot is in a structure; free robots crowding round are blue)
        pts = _lit(cam, RED)
        d = _norms(pts - g)
        ring = pts[(d > 0.02) & (d < 0.06)]
        if len(ring) >= 2:
            near = ring[np.argsort(_norms(ring - g))[:2]]
            out = g - near.mean(0)
        else:
            out = -g
        out = out / max(_norm(out), 1e-9)
        stand = g + (bot.radius + bot.grip_reach + 0.05) * out  # in front of the slot
        to_stand = _norm(stand)
        robot.gripper = False
        robot.timer += self.config.dt
        if robot.timer > 40.0:  # this slot has not worked out for a while: wander a bit
            if robot.timer > 50.0:
                robot.timer = 0.0
            self._wander(robot, o, rng, action, phototaxis=False)
            return
        if robot.count == 0 and to_stand > 0.02:
            # another free robot (blue) already nearer the slot: let it go first
            blue = _lit(cam, BLUE)
            if len(blue) and np.min(_norms(blue - stand)) + bot.radius < to_stand - 0.05:
                self._wheels(action, 0.0, 0.0)
                return
            prox = o[6:14]
            if prox[0] > 0.75 and self._robot_ahead(cam):  # someone in the way: give way
                side = 1.0 if prox[7] + prox[6] >= prox[1] + prox[2] else -1.0
                self._wheels(action, 0.0, 2.0 * side)
                return
            heading = math.atan2(stand[1], stand[0])
            fwd = bot.cruise_speed if abs(heading) < 0.6 else 0.0
            self._wheels(action, min(fwd, to_stand), float(np.clip(3.0 * heading, -3, 3)))
            return
        robot.count = 1  # lined up: drive in head-on
        heading = math.atan2(g[1], g[0])
        fwd = 0.4 * bot.cruise_speed if abs(heading) < 0.3 else 0.0
        self._wheels(action, fwd, float(np.clip(3.0 * heading, -3, 3)))
        # close the gripper only with the slot right at the tip, or a push would grip askew
        reach = bot.radius + bot.grip_reach + bot.grip_tolerance
        robot.gripper = _norm(g) < reach + 0.01 and abs(heading) < 0.25
        if _norm(g) > 0.2:  # lost it: line up again
            robot.count = 0

