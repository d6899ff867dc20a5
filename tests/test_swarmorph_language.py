"""SWARMORPH-script, the language half: parser and errors, printer, 5-bit symbols, library, shapes."""

from __future__ import annotations

import logging
import pickle
import random
import re
from collections import deque
from importlib import resources

import lark
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from swarmenv.swarmorph import (
    FLAGS,
    SCRIPTS,
    SLOTS,
    Command,
    Condition,
    If,
    Jump,
    Label,
    Program,
    ScriptError,
    Shape,
    ShapeError,
    SymbolError,
    bits,
    copies,
    decode,
    encode,
    format,
    from_bitstring,
    load_script,
    load_shape,
    matches,
    parse,
    parse_shape,
    script_target,
    script_text,
    to_bitstring,
)
from swarmenv.swarmorph.shape import format_shape

TARGETS = [name for name in SCRIPTS if name != "receive-and-execute"]


def _must_parse_or_fail_cleanly(text: str) -> Program | None:
    """parse's contract: a Program, or a ScriptError that points into the text; never anything else."""
    try:
        program = parse(text, "fuzz.swarmorph")
    except ScriptError as err:
        assert not err.message.startswith("cannot parse"), err  # the last-resort path means a bug
        assert err.filename == "fuzz.swarmorph" and err.line >= 1 and err.column >= 1
        assert str(err).startswith(f"fuzz.swarmorph:{err.line}:{err.column}: ")
        return None
    assert isinstance(program, Program)
    assert parse(format(program)) == program
    return program


# ----------------------------------------------------------------------------- grammar


def test_grammar_is_lalr_without_conflicts(caplog):
    text = resources.files("swarmenv.swarmorph").joinpath("grammar.lark").read_text()
    with caplog.at_level(logging.DEBUG, logger="lark"):
        lark.Lark(text, parser="lalr", debug=True)
    assert "conflict" not in caplog.text.lower()


def test_syntax_forms_parse_to_the_same_tree():
    assert parse('Label: "a"; Jump(a);') == parse('Label "a" Jump("a")') == parse("Label: a\nJump(a)")
    assert parse("Retreat(5s);") == parse("Retreat(5);") == Program((Command("Retreat", (5.0,)),))
    assert parse("SendScript(StopExecution())") == parse("SendScript(StopExecution(););")
    assert parse("if hole-detected then Notify() end;") == parse("if hole-detected then Notify(); end")
    both = "if hole-detected then Notify(); else if not object-detected then Connect(); else Disconnect() end"
    assert parse(both) == Program(
        (
            If(
                (
                    (Condition("hole-detected"), (Command("Notify"),)),
                    (Condition("object-detected", None, True), (Command("Connect"),)),
                ),
                (Command("Disconnect"),),
            ),
        )
    )


def test_else_then_if_on_a_new_line_is_else_if_and_else_semicolon_nests():
    chain = parse("if hole-detected then Connect(); else if object-detected then Notify(); end")
    assert len(chain.body[0].branches) == 2
    for between in ["\n", "\n  \n\t", "  // otherwise\n  ", "\n# c\n#d\n"]:
        text = f"if hole-detected then Connect(); else{between}if object-detected then Notify(); end"
        assert parse(text) == chain, repr(between)
    nested = parse("if hole-detected then Connect(); else;\n"
                   " if object-detected then Notify(); end\n Disconnect();\nend")
    inner = If(((Condition("object-detected"), (Command("Notify"),)),))
    assert nested.body[0].orelse == (inner, Command("Disconnect"))
    assert parse(format(nested)) == nested and "else;" in format(nested)
    alone = Program((If(((Condition("hole-detected"), ()),), (inner,)),))  # not the same tree as a chain
    assert parse(format(alone)) == alone
    with pytest.raises(ScriptError, match=r"6:1: unexpected 'end'.*'else if' at line 2, column 1.*'else;'"):
        parse(format(alone).replace("else;", "else"))  # a chain, and one "end" too many


# O'Grady et al. (2009), Script 1, as printed: each branch closed by "end", the next one
# opened by "else if" on the line after it. The "..." lines of the excerpt are left out,
# and so are its last two lines ("# Logic for the other morphologies", "end"): that "end"
# closes code the excerpt elides (see the next test).
PAPER_SCRIPT_1 = """\
Label: "PhototaxisAndLookForTasks"
Phototaxis();
if right-bridge-cue-detected then
  # Retreat off the reflective material
  Retreat();
  # Invite new connection from the left
  OpenConnSlot(left);
  # Send instructions to the connected s-bot
  SendRuleID(1);
  # Cross bridge
  Phototaxis();
  # Restart script
  Jump(PhototaxisAndLookForTasks);
end
else if left-bridge-cue-detected then
  # Retreat off the reflective material
  Retreat();
  # Invite new connection from the left
  OpenConnSlot(right);
  # Rest of the code is identical to code above
end
else if hole-detected then
  # Start a line morphology
end
else if object-detected then
  # Start a shovel morphology
end
else if conn-slot-detected then
  # Connect to a connection slot
  Connect();
  # Receive instructions
  ReceiveRuleID();
  # If a bridge is ahead
  if receivedruleid = 1 then
    # Phototaxis across the bridge
    Phototaxis();
    # Disconnect from the seed
    Disconnect();
    # Restart script
    Jump(PhototaxisAndLookForTasks);
  end
end
"""


def test_the_papers_end_then_else_if_form_is_one_if():
    program = parse(PAPER_SCRIPT_1)
    _, _, chain = program.body
    assert isinstance(chain, If) and chain.orelse == ()
    assert [c.name for c, _ in chain.branches] == ["right-bridge-cue-detected", "left-bridge-cue-detected",
                                                  "hole-detected", "object-detected", "conn-slot-detected"]
    assert chain.branches[2][1] == chain.branches[3][1] == ()
    connect = chain.branches[4][1]
    assert connect[:2] == (Command("Connect"), Command("ReceiveRuleID"))
    assert connect[2].branches[0][0] == Condition("receivedruleid", 1)
    # the same program written with one "end" for the whole chain
    single = re.sub(r"^end\n(?=else)", "", PAPER_SCRIPT_1, flags=re.M)
    assert single.count("end\n") == 2 and parse(single) == program
    # and with "end else" for a last branch
    assert parse("if hole-detected then Notify(); end else Connect(); end") == parse(
        "if hole-detected then Notify(); else Connect(); end")
    assert parse(format(program)) == program


def test_the_papers_excerpt_with_its_last_end_says_what_that_end_lacks():
    with pytest.raises(ScriptError) as info:
        parse(PAPER_SCRIPT_1 + "# Logic for the other morphologies\nend\n", "script1.swarmorph")
    assert str(info.value).startswith("script1.swarmorph:44:1: unexpected 'end'")
    assert "no if is open here" in info.value.message and "else;" not in info.value.message


def test_end_semicolon_closes_a_nested_if_before_the_else_of_the_if_around_it():
    nested = "if hole-detected then\n  if object-detected then Notify(); end"
    outer_else = parse(nested + ";\nelse\n  Connect();\nend")
    inner_else = parse(nested + "\nelse\n  Connect();\nend\nend")
    notify, connect = (Command("Notify"),), (Command("Connect"),)
    inner = If(((Condition("object-detected"), notify),))
    assert outer_else == Program((If(((Condition("hole-detected"), (inner,)),), connect),))
    assert inner_else.body[0].branches[0][1] == (If(inner.branches, connect),)
    assert parse(format(outer_else)) == outer_else and "end;" in format(outer_else)


def test_readme_example_parses():
    readme = resources.files("swarmenv.swarmorph").joinpath("scripts/README.md").read_text()
    example = re.findall(r"```\n(.*?)```", readme, re.S)[0]
    assert len(parse(example).body) == 4


# ------------------------------------------------------------------------------ errors

MALFORMED = [
    # (script, line, column, token, words the message must hold)
    ("SendRuleID(1):", 1, 14, ":", "';'"),
    ("RandomWalk()\nPhototaxis();", 2, 1, "Phototaxis", "';'"),
    ("RandomWalkX();", 1, 1, "RandomWalkX", "did you mean 'RandomWalk'"),
    ("OpenConnSlot(top);", 1, 14, "top", "connection slot"),
    ("OpenConnSlot(lefty);", 1, 14, "lefty", "did you mean 'left'"),
    ("OpenConnSlot();", 1, 14, ")", "connection slot"),
    ("SendRuleID(32);", 1, 12, "32", "0..31"),
    ("SendRuleID(-1);", 1, 12, "-1", "0..31"),
    ("SendRuleID(2.5);", 1, 12, "2.5", "whole number"),
    ("if receivedruleid = 40 then end", 1, 21, "40", "0..31"),
    ("Retreat(-5s);", 1, 9, "-5s", "negative"),
    ("Retreat(2.55);", 1, 9, "2.55", "multiple of 0.1"),
    ("Retreat(5sec);", 1, 9, "5sec", "seconds"),
    ("if hole-detected then\n  RandomWalk();\n", 3, 1, "", "'end'"),
    ("if hole-detecte then end", 1, 4, "hole-detecte", "did you mean 'hole-detected'"),
    ("if receivedruleid then end", 1, 4, "receivedruleid", "= N"),
    ("if received rule id = 1 then end", 1, 13, "rule", "'then'"),
    ("if hole-detected then end; else Notify(); end", 1, 28, "else", "'end;' closes its if"),
    ("if hole-detected then Notify(); else Connect(); end else Notify(); end", 1, 49, "end else",
     "nothing follows an 'else' branch"),
    ("Notify(); else Connect();", 1, 11, "else", "go on with an if"),
    ("Notify();\nend", 2, 1, "end", "no if is open here"),
    ("if hole-detected then\n  if object-detected then Notify(); end\nelse\n  Connect();\nend\n", 6, 1, "",
     "the 'end else' at line 2, column 37 goes on with the if"),
    ("if hole-detected then Connect(); else\n  if object-detected then Notify(); end\n  Notify();\nend", 4, 1,
     "end", "write 'else;' before it"),
    ("if hole-detected then end\nelse if\nthen end", 3, 1, "then", "a condition"),
    ("Disconnect: Retreat(5s);", 1, 11, ":", "'('"),
    ('Label: "open', 1, 8, '"open', "unterminated"),
    ("Jump(nowhere);", 1, 6, "nowhere", "unknown label"),
    ('Label: "a"\nNotify();\nLabel: a', 3, 8, "a", "duplicate label"),
    ("SendScript();", 1, 1, "SendScript", "at least one statement"),
    ("SendScript(Jump(top);); Label: top", 1, 17, "top", "unknown label"),
    ("Notify(); }", 1, 11, "}", "a statement"),
    ("StopExecution(1);", 1, 15, "1", "')'"),
    ("if not then end", 1, 8, "then", "condition"),
    ('Label: "' + "x" * 32 + '"', 1, 8, '"' + "x" * 32 + '"', "longer than 31"),
]


@pytest.mark.parametrize(("text", "line", "column", "token", "words"), MALFORMED)
def test_malformed_script_error_position_and_message(text, line, column, token, words):
    with pytest.raises(ScriptError) as info:
        parse(text, "bad.swarmorph")
    err = info.value
    assert (err.line, err.column) == (line, column), str(err)
    assert err.token == token
    assert words in err.message
    assert str(err) == f"bad.swarmorph:{line}:{column}: {err.message}"
    if token:
        assert token.strip('"') in err.message  # a quoted name is named without its quotes


def test_duplicate_label_names_the_first_one():
    with pytest.raises(ScriptError, match=r"first defined at line 1, column 8"):
        parse('Label: "a"\nLabel: "a"')


def test_script_error_pickles():
    with pytest.raises(ScriptError) as info:
        parse("Jump(x);", "f.swarmorph")
    again = pickle.loads(pickle.dumps(info.value))
    assert str(again) == str(info.value) and again.token == "x"


def test_deep_nesting_is_an_error_not_a_crash():
    for text in ["if hole-detected then " * 400 + "end " * 400, "SendScript(" * 400 + "Notify()" + ")" * 400]:
        with pytest.raises(ScriptError, match="nested deeper than 32"):
            parse(text)
    assert _must_parse_or_fail_cleanly("if hole-detected then " * 32 + "end " * 32) is not None
    assert _must_parse_or_fail_cleanly("(" * 5000) is None


# ----------------------------------------------------------------------------- library


@pytest.mark.parametrize("name", SCRIPTS)
def test_library_script_parses_and_round_trips(name):
    program = load_script(name)
    assert program.body
    assert parse(format(program)) == program
    assert format(parse(format(program))) == format(program)
    symbols = encode(program)
    assert decode(symbols) == program
    assert all(0 <= s <= 31 for s in symbols)
    assert bits(program) == 5 * len(symbols)
    assert from_bitstring(to_bitstring(symbols)) == symbols


def test_library_lookup_errors_list_the_names(tmp_path):
    with pytest.raises(ValueError, match="valid names: line, horseshoe"):
        load_script("hexagon")
    with pytest.raises(ValueError, match="valid names"):
        script_target("hexagon")
    path = tmp_path / "mine.swarmorph"
    path.write_text("Notify();\nJump(nowhere);\n")
    with pytest.raises(ScriptError, match=r"mine\.swarmorph:2:6: Jump to unknown label"):
        load_script(path)
    (tmp_path / "copy.swarmorph").write_text(script_text("shovel"))
    (tmp_path / "copy.shape").write_text(format_shape(load_shape("shovel")))
    assert load_script(tmp_path / "copy.swarmorph") == load_script("shovel")
    assert load_shape(str(tmp_path / "copy.shape")).edges == load_shape("shovel").edges
    assert script_target("receive-and-execute") is None
    assert "ReceiveScript();" in script_text("receive-and-execute")


def test_paper_transcriptions():
    receiver = parse("SearchForConnSlot(); ReceiveScript(); ExecuteReceivedScript();")
    assert load_script("receive-and-execute") == receiver
    stop = Command("StopExecution")
    step = load_script("step-replicator").body[3]
    sent = (Command("OpenConnSlot", ("left",)), Command("SendScript", (Program((stop,)),)), stop)
    assert step.args[0].body == sent
    rule3 = load_script("lines-of-three").body[2].branches[0][1][-1]
    assert rule3.branches[0][0] == Condition("receivedruleid", 3)
    assert rule3.branches[0][1][:2] == (Command("Disconnect"), Command("Retreat", (5.0,)))


def _grow(program: Program, robots: int) -> list[list]:
    """Test oracle, not the interpreter: the connection graph a script grows with `robots` robots.

    Robots join one at a time at the oldest open slot; a robot that finds a slot runs
    the script with conn-slot-detected (and the rule id it is sent), or runs the script
    it is sent; the first robot runs it with hole-detected (or runs it as it is).
    """
    grips: dict[int, tuple[int, str]] = {}
    pending = deque([(0, program, None, True)])
    joined = 1

    def run(me, body, script, env) -> bool:
        nonlocal joined
        slot = None
        for stmt in body:
            if isinstance(stmt, If):
                for cond, branch in stmt.branches:
                    value = env.get(cond.name) if cond.value is None else env.get(cond.name) == cond.value
                    if bool(value) != cond.negated:
                        if not run(me, branch, script, env):
                            return False
                        break
                else:
                    if not run(me, stmt.orelse, script, env):
                        return False
            elif isinstance(stmt, Command):
                if stmt.name == "StopExecution":
                    return False
                if stmt.name == "Disconnect":
                    grips.pop(me, None)
                if stmt.name == "OpenConnSlot":
                    slot = stmt.args[0]
                if stmt.name in ("SendRuleID", "SendScript"):
                    if joined == robots:
                        return False  # nobody left to fill the slot: wait forever
                    grips[joined] = (me, slot)
                    arg = stmt.args[0]
                    sent = script if arg == "self" else arg if isinstance(arg, Program) else None
                    pending.append((joined, sent or program, arg if sent is None else None, False))
                    joined += 1
        return True

    while pending:
        me, script, rule, first = pending.popleft()
        env = {"hole-detected": first, "conn-slot-detected": not first, "receivedruleid": rule}
        run(me, script.body, script, env)
    return [[a, b, slot] for a, (b, slot) in grips.items()]


@pytest.mark.parametrize("name", ["line", "horseshoe", "shovel", "square"])
def test_rule_based_script_grows_its_shape(name):
    shape = script_target(name)
    graph = _grow(load_script(name), shape.robots + 3)  # the extra robots find no slot
    assert matches(graph, shape, exact=True)


@pytest.mark.parametrize(
    "name", ["lines-of-three", "mini-squares", "triangle-replicator", "step-replicator", "line-replicator"]
)
def test_replicating_script_grows_copies(name):
    shape = script_target(name)
    graph = _grow(load_script(name), 3 * shape.robots + 1)  # the robot that leaves seeds the next copy
    assert copies(graph, shape) == 3


# ----------------------------------------------------------------------------- symbols


def test_symbol_table_examples():
    assert encode(parse("Retreat(5s); Retreat(10s); Retreat();")) == (13, 1, 18, 13, 3, 4, 14)
    assert encode(parse("OpenConnSlot(back); SendRuleID(7);")) == (2, 3, 5, 7)
    assert encode(parse('Label: "aZ9é"')) == (16, 4, 0, 28, 25, 29, 9, 30, 0, 0, 0, 7, 9)
    assert encode(parse("if not receivedruleid = 3 then end")) == (18, 6, 5, 3, 21)
    assert encode(parse("SendScript(StopExecution();); SendScript(self);")) == (8, 15, 22, 7)
    assert bits(load_script("receive-and-execute")) == 15


@pytest.mark.parametrize(
    ("symbols", "words"),
    [
        ([23], "not a statement"),
        ([2], "ends inside a connection slot"),
        ([2, 7], "connection slot"),
        ([18, 0], "ends inside an if"),
        ([21], "not a statement"),
        ([8, 22], "at least one statement"),
        ([17, 1, 0], "unknown label"),
        ([16, 1, 0, 16, 1, 0], "duplicate label"),
        ([16, 0], "cannot be empty"),
        ([16, 1, 30, 0, 0, 0, 3, 1], "canonical"),  # 'a' (code point 97 = 3*32 + 1) escaped
        ([18, 0, 20, 21], "empty body"),
        ([13, 31], "ends inside a retreat time"),
        ([16, 1, 30, 31, 31, 31, 31, 31], "beyond Unicode"),
        ([18, 7], "not a condition"),
        ([18, 6, 6, 0, 21], "not a condition"),
        ([32], "5-bit symbol"),
        ([True], "5-bit symbol"),
    ],
)
def test_malformed_symbols(symbols, words):
    with pytest.raises(SymbolError, match=re.escape(words)) as info:
        decode(symbols)
    assert 0 <= info.value.index <= len(symbols)


def test_encode_rejects_invalid_trees():
    with pytest.raises(ValueError, match="unknown connection slot"):
        encode(Program((Command("OpenConnSlot", ("top",)),)))
    with pytest.raises(ValueError, match="unknown command"):
        encode(Program((Command("Fly"),)))
    with pytest.raises(SymbolError):
        from_bitstring("0101")


# ------------------------------------------------------------------ property tests

_SNIPPETS = [
    "RandomWalk();",
    "OpenConnSlot(back-left);",
    "SendRuleID(3);",
    "Retreat(5s);",
    "if hole-detected then",
    "else if receivedruleid = 2 then",
    "else",
    "end",
    'Label: "x"',
    "Jump(x);",
    "SendScript(",
    ")",
    "self",
    ";",
    ":",
    "(",
    "not",
    "receivedruleid",
    "=",
    "//c\n",
    "#c\n",
    '"',
    "\n",
    " ",
    "-",
    "7",
    "x",
]

_NAMES = st.text(
    alphabet=st.characters(exclude_characters='"\\\r\n', exclude_categories=("Cs",)), min_size=1, max_size=8
)


def _program(max_depth: int = 3):
    """Valid programs: every label a jump names is defined in the same scope."""
    conds = st.one_of(
        st.builds(Condition, st.sampled_from(FLAGS), st.none(), st.booleans()),
        st.builds(Condition, st.just("receivedruleid"), st.integers(0, 31), st.booleans()),
    )
    simple = st.one_of(
        st.builds(Command, st.sampled_from(["RandomWalk", "Notify", "StopExecution", "ReceiveScript"])),
        st.builds(lambda s: Command("OpenConnSlot", (s,)), st.sampled_from(SLOTS)),
        st.builds(lambda n: Command("SendRuleID", (n,)), st.integers(0, 31)),
        st.builds(lambda t: Command("Retreat", (t / 10,)), st.integers(0, 1023)),
        st.just(Command("Retreat")),
        st.just(Command("SendScript", ("self",))),
    )

    def extend(inner):
        body = st.lists(inner, max_size=4).map(tuple)
        sent = st.lists(inner, min_size=1, max_size=3).map(tuple)  # labels live at top level only
        return st.one_of(
            st.builds(lambda b: Command("SendScript", (Program(b),)), sent),
            st.builds(If, st.lists(st.tuples(conds, body), min_size=1, max_size=3).map(tuple), body),
        )

    statements = st.recursive(simple, extend, max_leaves=12)

    def with_labels(body, names):
        labels = tuple(Label(n) for n in dict.fromkeys(names))
        jumps = tuple(Jump(label.name) for label in labels)
        return Program(labels + body + jumps)

    return st.builds(with_labels, st.lists(statements, max_size=6).map(tuple), st.lists(_NAMES, max_size=2))


@settings(max_examples=300, deadline=None)
@given(_program())
def test_random_programs_round_trip(program):
    assert parse(format(program)) == program
    assert decode(encode(program)) == program


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.one_of(st.text(max_size=80), st.lists(st.sampled_from(_SNIPPETS), max_size=30).map(" ".join)))
def test_random_text_parses_or_fails_cleanly(text):
    _must_parse_or_fail_cleanly(text)


@settings(max_examples=400, deadline=None)
@given(st.sampled_from(SCRIPTS), st.randoms(use_true_random=False), st.integers(1, 4))
def test_mutated_library_scripts_parse_or_fail_cleanly(name, rng, edits):
    text = script_text(name)
    tokens = re.findall(r"\w[\w-]*|\S|\s+", text)
    for _ in range(edits):
        kind, i = rng.randrange(4), rng.randrange(len(tokens) + 1)
        if kind == 0 and tokens:
            del tokens[min(i, len(tokens) - 1)]
        elif kind == 1:
            tokens.insert(i, rng.choice(_SNIPPETS))
        else:
            joined = "".join(tokens)
            j = rng.randrange(len(joined) + 1)
            joined = joined[:j] + (rng.choice('();:"=-# \nx5') if kind == 2 else "") + joined[j + 1 :]
            tokens = re.findall(r"\w[\w-]*|\S|\s+", joined)
    _must_parse_or_fail_cleanly("".join(tokens))


@settings(max_examples=1000, deadline=None)
@given(st.lists(st.integers(0, 31), max_size=40))
def test_random_symbols_decode_or_fail_cleanly(symbols):
    try:
        program = decode(symbols)
    except SymbolError as err:
        assert 0 <= err.index <= len(symbols)
        return
    assert encode(program) == tuple(symbols)
    assert parse(format(program)) == program


# ------------------------------------------------------------------------------ shapes


def _relabel(shape: Shape, rng: random.Random, offset: int = 100) -> list[list]:
    ids = list(range(offset, offset + shape.robots))
    rng.shuffle(ids)
    edges = [[ids[a], ids[b], slot] for a, b, slot in shape.edges]
    rng.shuffle(edges)
    return edges


@pytest.mark.parametrize("name", TARGETS)
def test_shape_matches_itself_relabelled(name):
    shape = load_shape(name)
    assert parse_shape(format_shape(shape), name) == shape
    rng = random.Random(name)
    for _ in range(5):
        graph = _relabel(shape, rng)
        assert matches(graph, shape, exact=True)
        assert copies(graph, shape) == 1


@pytest.mark.parametrize("name", TARGETS)
def test_shape_checker_rejects_near_misses(name):
    shape = load_shape(name)
    rng = random.Random(name)
    graph = _relabel(shape, rng)
    wrong_slot = [list(e) for e in graph]
    wrong_slot[0][2] = next(
        s
        for s in SLOTS
        if s != wrong_slot[0][2] and all(e[2] != s or e[1] != wrong_slot[0][1] for e in graph)
    )
    assert not matches(wrong_slot, shape)
    missing = graph[1:]
    assert not matches(missing, shape)
    leaf = next(e[0] for e in graph if all(f[1] != e[0] for f in graph))
    free = next(s for s in SLOTS)
    extra = [*graph, [999, leaf, free]]
    assert not matches(extra, shape)
    assert matches([*graph, [998, 999, "back"]], shape) and not matches(
        [*graph, [998, 999, "back"]], shape, exact=True
    )


def test_copies_counts_entities_exactly_the_shape():
    shape = load_shape("mini-squares")
    rng = random.Random(1)
    graph = _relabel(shape, rng, 0) + _relabel(shape, rng, 10) + [["s1", "s2", "back"]]
    graph += [["c1", "c2", "left"], ["c2", "c1", "left"]]  # a cycle: as many edges as robots, never a shape
    rng.shuffle(graph)
    assert copies(graph, shape) == 2
    assert matches(graph, shape) and not matches(graph, shape, exact=True)
    assert copies([], shape) == 0


def test_long_line_needs_no_recursion():
    n = 5000
    line = Shape("long", n, tuple((i, i - 1, "back") for i in range(1, n)))
    assert matches([[f"r{i}", f"r{i - 1}", "back"] for i in range(n - 1, 0, -1)], line)


def test_graph_with_a_robot_gripping_twice_is_rejected():
    with pytest.raises(ValueError, match="grips two robots"):
        copies([[1, 0, "back"], [1, 2, "left"]], load_shape("line"))


@pytest.mark.parametrize(
    ("text", "line", "words"),
    [
        ("1 0 back\n2 1\n", 2, "expected 'gripping_robot"),
        ("# c\n1 0 top\n", 2, "unknown connection slot"),
        ("1 0 back\n1 0 left\n", 2, "already grips"),
        ("1 0 back\n2 0 back\n", 2, "already filled"),
        ("1 0 back\nx 1 back\n", 2, "whole numbers"),
        ("robots 2\n1 0 back\n2 1 back\n", 3, "0..1"),
        ("robots two\n", 1, "robots N"),
        ("0 1 back\n", 1, "seed"),
        ("\n\n3 3 back\n", 3, "itself"),
        ("1 2 back\n2 1 back\n", 1, "cycle"),
    ],
)
def test_shape_file_errors_carry_line_numbers(text, line, words):
    with pytest.raises(ShapeError) as info:
        parse_shape(text, "bad", "bad.shape")
    assert info.value.line == line and words in info.value.message
    assert str(info.value).startswith(f"bad.shape:{line}: ")


def test_disconnected_shape_is_an_error():
    with pytest.raises(ShapeError, match="not connected"):
        parse_shape("robots 4\n1 0 back\n2 1 back\n")
