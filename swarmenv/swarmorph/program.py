"""The SWARMORPH-script syntax tree (frozen dataclasses), its vocabulary, and the pretty printer.

A script is a :class:`Program`: a tuple of statements, each a :class:`Command`,
an :class:`If`, a :class:`Label` or a :class:`Jump`. Nodes compare by value, so a
parsed script, a decoded symbol sequence and a hand-built tree are equal when they
say the same thing. Command arguments, by command:

===================  ======================================================
``OpenConnSlot``     ``(slot,)`` — one of :data:`SLOTS`
``SendRuleID``       ``(rule_id,)`` — an int in 0..31
``Retreat``          ``(seconds,)`` — a float, a multiple of 0.1 in 0..102.3;
                     ``()`` means the interpreter's default time
``SendScript``       ``("self",)`` or ``(Program,)`` — an inline script
all others           ``()``
===================  ======================================================

:func:`format` prints a program so that parsing the text gives an equal program.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

# Counter-clockwise from the gripper (bearing 0): slot i sits at 45·(i+1) degrees.
SLOTS: tuple[str, ...] = ("front-left", "left", "back-left", "back", "back-right", "right", "front-right")

# Boolean conditions; "receivedruleid" is the one that compares with a number.
FLAGS: tuple[str, ...] = (
    "hole-detected",
    "conn-slot-detected",
    "object-detected",
    "left-bridge-cue-detected",
    "right-bridge-cue-detected",
)
RULE_ID_CONDITION = "receivedruleid"
CONDITIONS: tuple[str, ...] = (*FLAGS, RULE_ID_CONDITION)

NULLARY_COMMANDS: tuple[str, ...] = (
    "RandomWalk",
    "Phototaxis",
    "SearchForConnSlot",
    "Connect",
    "ReceiveRuleID",
    "ReceiveScript",
    "ExecuteReceivedScript",
    "Notify",
    "Disconnect",
    "StopExecution",
)
COMMANDS: tuple[str, ...] = (*NULLARY_COMMANDS, "OpenConnSlot", "SendRuleID", "Retreat", "SendScript")

SELF = "self"
MAX_RULE_ID = 31  # a rule id travels as one 5-bit symbol
MAX_RETREAT_TENTHS = 1023  # a time travels as two 5-bit symbols of tenths of a second
MAX_NAME_LENGTH = 31  # a label name travels with a one-symbol length
MAX_DEPTH = 32  # nesting of if / SendScript bodies; bounds recursion everywhere

# A name printed bare must lex as one WORD token of the grammar (reserved words excluded).
RESERVED: tuple[str, ...] = ("if", "then", "else", "end", "not", "self")
WORD_RE = re.compile(rf"(?!({'|'.join(RESERVED)})(?![A-Za-z0-9_-]))[A-Za-z_][A-Za-z0-9_]*(-[A-Za-z0-9_]+)*")
NAME_FORBIDDEN = frozenset('"\\\r\n')  # what a quoted name cannot hold


def slot_bearing(slot: str) -> float:
    """The bearing of a slot in degrees, counter-clockwise from the robot's front."""
    return 45.0 * (SLOTS.index(slot) + 1)


@dataclass(frozen=True)
class Condition:
    """A branch condition: a flag, or ``receivedruleid = value``; ``negated`` for ``not``."""

    name: str
    value: int | None = None
    negated: bool = False


@dataclass(frozen=True)
class Command:
    """A primitive behaviour and its arguments (see the module docstring)."""

    name: str
    args: tuple = ()


@dataclass(frozen=True)
class Label:
    """A jump target; names are local to the script (or inline SendScript body) holding them."""

    name: str


@dataclass(frozen=True)
class Jump:
    """Continue execution at the label of this name."""

    name: str


@dataclass(frozen=True)
class If:
    """``if c1 then b1 else if c2 then b2 ... else orelse end``: the first true branch runs."""

    branches: tuple[tuple[Condition, tuple[Statement, ...]], ...]
    orelse: tuple[Statement, ...] = ()


Statement = Command | If | Label | Jump


@dataclass(frozen=True)
class Program:
    """A whole script: the statements executed in order."""

    body: tuple[Statement, ...] = ()


def format_time(seconds: float) -> str:
    """Retreat's argument as written: ``5s``, ``2.5s``."""
    tenths = round(seconds * 10)
    whole, frac = divmod(tenths, 10)
    return f"{whole}s" if frac == 0 else f"{whole}.{frac}s"


def format_name(name: str) -> str:
    """A label name as Jump's argument: bare when it is a plain word, quoted otherwise."""
    return name if WORD_RE.fullmatch(name) else f'"{name}"'


def format_condition(cond: Condition) -> str:
    text = cond.name if cond.value is None else f"{cond.name} = {cond.value}"
    return f"not {text}" if cond.negated else text


def _one_line(stmt: Statement) -> str | None:
    """The statement on one line with its ';', or None when it needs a block layout."""
    if isinstance(stmt, Jump):
        return f"Jump({format_name(stmt.name)});"
    if not isinstance(stmt, Command):
        return None
    if stmt.name == "SendScript" and stmt.args and isinstance(stmt.args[0], Program):
        parts = [_one_line(s) for s in stmt.args[0].body]
        if any(p is None for p in parts):
            return None
        return f"SendScript({' '.join(parts)});"  # type: ignore[arg-type]
    if stmt.name == "Retreat" and stmt.args:
        return f"Retreat({format_time(stmt.args[0])});"
    return f"{stmt.name}({''.join(str(a) for a in stmt.args)});"


def _block(body: tuple[Statement, ...], depth: int, out: list[str], indent: str,
           before_clause: bool = False) -> None:
    """Print ``body``; ``before_clause`` when an ``else`` or ``else if`` of the enclosing if
    comes next, so that a last nested if ends with "end;" (a bare "end" there would let the
    nested if take that clause)."""
    pad = indent * depth
    for k, stmt in enumerate(body):
        line = _one_line(stmt)
        if line is not None:
            out.append(pad + line)
        elif isinstance(stmt, Label):
            out.append(f'{pad}Label: "{stmt.name}"')
        elif isinstance(stmt, Command):  # SendScript whose body has blocks or labels
            out.append(pad + "SendScript(")
            _block(stmt.args[0].body, depth + 1, out, indent)
            out.append(pad + ");")
        elif isinstance(stmt, If):
            for i, (cond, branch) in enumerate(stmt.branches):
                out.append(f"{pad}{'if' if i == 0 else 'else if'} {format_condition(cond)} then")
                last = i == len(stmt.branches) - 1 and not stmt.orelse
                _block(branch, depth + 1, out, indent, before_clause=not last)
            if stmt.orelse:
                # "else" then "if" is "else if" on any line; "else;" keeps a leading if nested
                nested = isinstance(stmt.orelse[0], If)
                out.append(pad + ("else;" if nested else "else"))
                _block(stmt.orelse, depth + 1, out, indent)
            out.append(pad + ("end;" if before_clause and k == len(body) - 1 else "end"))
        else:
            raise TypeError(f"not a SWARMORPH statement: {stmt!r}")


def format(program: Program, indent: str = "    ") -> str:
    """The script as text, one statement a line; ``parse(format(p)) == p``."""
    out: list[str] = []
    _block(program.body, 0, out, indent)
    return "".join(line + "\n" for line in out)
