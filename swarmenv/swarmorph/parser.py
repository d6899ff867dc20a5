"""Parse SWARMORPH-script text into a Program, with errors that name the line, column and token.

``parse(text, filename)`` returns a :class:`~swarmenv.swarmorph.program.Program`
or raises :class:`~swarmenv.swarmorph.errors.ScriptError`; no other exception
leaves it, whatever the input. The grammar is ``grammar.lark`` (LALR(1)); its
header documents the syntax decisions: ``;`` after each simple statement (optional
on the last one of a block), ``Label: "name"`` / ``Jump(name)``,
``SendScript(self)`` or ``SendScript(<statements>)`` with the inline statements
written like a script body, e.g.
``SendScript(OpenConnSlot(left); SendScript(StopExecution();); StopExecution(););``.
After parsing, :func:`~swarmenv.swarmorph.semantics.problems` checks slot and
condition names, rule ids (0..31), retreat times and labels (no duplicates, no
jump to an unknown one); the earliest problem in the text is reported.
"""

from __future__ import annotations

import re
from functools import lru_cache
from importlib import resources

from lark import Lark, Token, Tree
from lark.exceptions import LarkError, UnexpectedInput, UnexpectedToken
from lark.lark import PostLex

from swarmenv.swarmorph.errors import ScriptError
from swarmenv.swarmorph.program import (
    COMMANDS,
    FLAGS,
    MAX_DEPTH,
    MAX_RULE_ID,
    RULE_ID_CONDITION,
    SELF,
    SLOTS,
    WORD_RE,
    Command,
    Condition,
    If,
    Jump,
    Label,
    Program,
    Statement,
)
from swarmenv.swarmorph.semantics import closest, problems

_STATEMENT_STARTS = frozenset(name.upper() for name in COMMANDS) | {"IF", "LABEL", "JUMP"}

# Order and wording of the terminals an error says were expected.
_EXPECTED_NAMES: dict[str, str] = {
    "SEMICOLON": "';'",
    "LPAR": "'('",
    "RPAR": "')'",
    "COLON": "':'",
    "EQUAL": "'='",
    "THEN": "'then'",
    "ELSE_IF": "'else if'",
    "ELSE": "'else'",
    "END": "'end'",
    "NOT": "'not'",
    "SELF": "'self'",
    "WORD": "a name",
    "NUMBER": "a number",
    "STRING": "a quoted name",
    "$END": "end of input",
}

# What goes between the parentheses of each command, for "expected ..." after "(".
_ARGUMENT_HINTS: dict[str, str] = {
    "OPENCONNSLOT": f"a connection slot ({', '.join(SLOTS)})",
    "SENDRULEID": "a rule id (0..31)",
    "RETREAT": "a time in seconds such as 5s, or ')'",
    "JUMP": "a label name",
    "SENDSCRIPT": "'self' or a list of statements",
}
_CONDITION_HINT = f"a condition ({', '.join(FLAGS)}, {RULE_ID_CONDITION} = N), optionally after 'not'"

_WHOLE_NUMBER = re.compile(r"-?[0-9]{1,9}")
_TOKEN_AT = re.compile(r'"[^"\r\n]*|[A-Za-z0-9_.\-]+|\S')
_KEYWORDS = frozenset({"if", "then", "else", "end", "not", "self", "Label", "Jump"})
# Keywords the lexer joins across space, line breaks and comments (see grammar.lark).
_JOINED = frozenset({"ELSE_IF", "END_ELSE", "END_ELSE_IF"})
_CLAUSES = frozenset({"ELSE", "ELSE_IF", "END_ELSE", "END_ELSE_IF"})
_COMMENT = re.compile(r"(//|#)[^\n]*")


class _KeywordsAsWords(PostLex):
    """Lets every lexer state see WORD, so that 'RandomWalkX' is one unknown word, not a keyword + 'X'."""

    always_accept = ("WORD",)

    def process(self, stream):
        return stream


@lru_cache(maxsize=1)
def _lark() -> Lark:
    text = resources.files("swarmenv.swarmorph").joinpath("grammar.lark").read_text(encoding="utf-8")
    return Lark(text, parser="lalr", postlex=_KeywordsAsWords(), maybe_placeholders=False)


def _join(parts: list[str]) -> str:
    return parts[0] if len(parts) == 1 else ", ".join(parts[:-1]) + " or " + parts[-1]


def _describe_expected(names: set[str]) -> str:
    parts = ["a statement"] if names & _STATEMENT_STARTS else []
    parts += [text for key, text in _EXPECTED_NAMES.items() if key in names]
    return _join(parts) if parts else "nothing more"


def _end_position(text: str) -> tuple[int, int]:
    return text.count("\n") + 1, len(text) - (text.rfind("\n") + 1) + 1


class _Builder:
    """Turns the lark tree into the AST, remembering each node's tokens for error positions."""

    def __init__(self, filename: str) -> None:
        self.filename = filename
        self.tokens: dict[int, dict[str, Token]] = {}
        self.nodes: list[object] = []  # keeps nodes alive so that their ids stay unique

    def error(self, message: str, tok: Token) -> ScriptError:
        return ScriptError(message, self.filename, tok.line, tok.column, str(tok))

    def _note(self, node, **tokens: Token):
        self.tokens[id(node)] = tokens
        self.nodes.append(node)
        return node

    def _whole(self, tok: Token, what: str) -> int:
        if not _WHOLE_NUMBER.fullmatch(tok):
            if re.fullmatch(r"-?[0-9]+", tok):
                raise self.error(f"{what} {tok} is outside 0..{MAX_RULE_ID}", tok)
            raise self.error(f"{what} must be a whole number, got '{tok}'", tok)
        return int(tok)

    def block(self, tree: Tree, depth: int) -> tuple[Statement, ...]:
        return tuple(self.statement(child, depth) for child in tree.children)

    def _nested(self, tok: Token, depth: int) -> None:
        if depth >= MAX_DEPTH:
            raise self.error(f"blocks nested deeper than {MAX_DEPTH} levels", tok)

    def statement(self, tree: Tree, depth: int) -> Statement:
        kind, kids = tree.data, tree.children
        if kind == "if_stmt":
            return self.if_stmt(kids, depth)
        head = kids[0]
        if kind == "nullary":
            return self._note(Command(str(head), ()), name=head)
        if kind == "open_slot":
            return self._note(Command("OpenConnSlot", (str(kids[1]),)), name=head, arg=kids[1])
        if kind == "send_rule":
            rule = self._whole(kids[1], "rule id")
            return self._note(Command("SendRuleID", (rule,)), name=head, arg=kids[1])
        if kind == "retreat":
            if len(kids) == 1:
                return self._note(Command("Retreat", ()), name=head)
            return self._note(Command("Retreat", (float(kids[1].rstrip("s")),)), name=head, arg=kids[1])
        if kind == "send_self":
            return self._note(Command("SendScript", (SELF,)), name=head)
        if kind == "send_body":
            self._nested(head, depth)
            body = Program(self.block(kids[1], depth + 1))
            return self._note(Command("SendScript", (body,)), name=head)
        name_tok = kids[-1]
        name = name_tok[1:-1] if name_tok.type == "STRING" else str(name_tok)
        node = Label(name) if kind == "label" else Jump(name)
        return self._note(node, name=name_tok)

    def condition(self, tree: Tree) -> Condition:
        kids = list(tree.children)
        negated = kids[0].type == "NOT"
        if negated:
            kids.pop(0)
        word = kids[0]
        value = self._whole(kids[1], "rule id") if len(kids) > 1 else None
        tokens = {"name": word, "arg": kids[1]} if len(kids) > 1 else {"name": word}
        return self._note(Condition(str(word), value, negated), **tokens)

    def if_stmt(self, kids: list, depth: int) -> If:
        cond = self.condition(kids[0])
        self._nested(self.tokens[id(cond)]["name"], depth)
        branches = [(cond, self.block(kids[1], depth + 1))]
        orelse: tuple[Statement, ...] = ()
        for clause in kids[2:]:
            if clause.data == "elif_clause":
                _, cond_tree, body = clause.children
                branches.append((self.condition(cond_tree), self.block(body, depth + 1)))
            else:  # the ELSE or END_ELSE token, then the body
                orelse = self.block(clause.children[-1], depth + 1)
        return self._note(If(tuple(branches), orelse), name=self.tokens[id(cond)]["name"])


def _words(tok: Token) -> str:
    """A token as it reads: a joined keyword ("end" newline "else") as its words, "end else"."""
    if tok.type in _JOINED:
        return " ".join(_COMMENT.sub(" ", str(tok)).split())
    return str(tok)


def _consumed(stack: list) -> list[Token]:
    """The tokens the parser took before an error, in order (without recursion: a tree
    of nested ifs may be deep)."""
    out: list[Token] = []
    todo = list(reversed(stack))
    while todo:
        item = todo.pop()
        if isinstance(item, Token):
            out.append(item)
        elif isinstance(item, Tree):
            todo.extend(reversed(item.children))
    return out


_END_SEMICOLON = re.compile(r"\bend[ \t\r\n]*;(?:[ \t\r\n]|(?://|#)[^\n]*)*\Z")


def _hints(token_type: str, expected: set[str], stack: list, before: str) -> str:
    """Why an 'else' or 'end' may not be where the writer thought: notes for the message;
    ``before`` is the text up to the offending token."""
    notes = []
    seen = _consumed(stack)
    if token_type in _CLAUSES and not expected & _CLAUSES:
        if _END_SEMICOLON.search(before[-200:]):  # the parser's stack no longer holds the ';'
            notes.append("'end;' closes its if for good; without the ';' an 'else' goes on with it")
        else:
            notes.append("'else' and 'else if' go on with an if, before its 'end' or right after the "
                         "'end' of one of its branches; nothing follows an 'else' branch but 'end'")
    if token_type == "END" and "END" not in expected:
        notes.append("no if is open here for this 'end' to close")
    if token_type in ("END", "$END", *_CLAUSES):
        joined = [t for t in seen if t.type in ("END_ELSE", "END_ELSE_IF")]
        split = [t for t in seen if t.type in ("ELSE_IF", "END_ELSE_IF")
                 and "\n" in _COMMENT.sub("", str(t)).partition("else")[2]]  # "else" and "if" apart
        if joined and token_type != "END":
            t = joined[-1]
            notes.append(f"the '{_words(t)}' at line {t.line}, column {t.column} goes on with the if "
                         f"that 'end' is in; to close a nested if before an 'else' of the if around it, "
                         f"write 'end;'")
        if split and token_type == "END":
            t = split[-1]
            notes.append(f"the '{_words(t)}' at line {t.line}, column {t.column} is one more branch of "
                         f"the same if, though on separate lines; to nest an if in an else block, "
                         f"write 'else;' before it")
    return f" ({'; '.join(notes)})" if notes else ""


def _syntax_error(err: UnexpectedInput, text: str, filename: str) -> ScriptError:
    """A lark error, said in the script's terms: the token found and what could have come instead."""
    expected: set[str] = set(getattr(err, "expected", None) or getattr(err, "allowed", None) or ())
    stack: list = []
    try:
        parser = err.interactive_parser  # exact set: the lexer's sets include WORD everywhere
        expected = set(parser.accepts())
        stack = list(parser.parser_state.value_stack)
    except (AttributeError, KeyError, LarkError):
        expected.discard("WORD")
    want = _describe_expected(expected)
    last = stack[-1] if stack else None
    if isinstance(last, Token) and last.type == "LPAR" and len(stack) > 1:
        want = _ARGUMENT_HINTS.get(getattr(stack[-2], "type", ""), want)
    elif isinstance(last, Token) and last.type in ("IF", "ELSE_IF", "END_ELSE_IF", "NOT"):
        want = _CONDITION_HINT

    if isinstance(err, UnexpectedToken) and err.token.type == "$END":
        line, column = _end_position(text)
        hints = _hints("$END", expected, stack, text)
        return ScriptError(f"unexpected end of input; expected {want}{hints}", filename, line, column, "")
    hints = ""
    if isinstance(err, UnexpectedToken):
        token = _words(err.token)
        line, column = err.token.line, err.token.column
        hints = _hints(err.token.type, expected, stack, text[: err.token.start_pos])
    else:  # UnexpectedCharacters: no token, only the place where none matched
        pos = getattr(err, "pos_in_stream", 0) or 0
        match = _TOKEN_AT.match(text, pos)
        token = match.group() if match else text[pos : pos + 1]
        line, column = max(err.line, 1), max(err.column, 1)
        if token.startswith('"'):
            msg = f"unterminated string '{token}'; a quoted name ends with '\"' on the same line"
            return ScriptError(msg, filename, line, column, token)
    found = f"'{token}'"
    if WORD_RE.fullmatch(token) and token not in _KEYWORDS and expected & _STATEMENT_STARTS:
        close = closest(token, COMMANDS)
        found += f" (not a command; did you mean '{close}'?)" if close else " (not a command)"
    if token == ":" and "SEMICOLON" in expected:
        want += " (statements end with ';', not ':')"
    return ScriptError(f"unexpected {found}; expected {want}{hints}", filename, line, column, token)


def _parse(text: str, filename: str) -> Program:
    try:
        tree = _lark().parse(text)
    except UnexpectedInput as err:
        raise _syntax_error(err, text, filename) from None
    builder = _Builder(filename)
    program = Program(builder.block(tree.children[0], 0))
    found = problems(program)
    if not found:
        return program

    def where(problem) -> Token:
        tokens = builder.tokens.get(id(problem.node), {})
        return tokens.get(problem.part) or tokens["name"]

    first = min(found, key=lambda p: (where(p).line, where(p).column))
    tok = where(first)
    message = first.message
    if str(tok) not in message and str(tok).strip('"') not in message:
        message += f" (at '{tok}')"
    if first.related is not None:
        other = builder.tokens[id(first.related)]["name"]
        message += f" (first defined at line {other.line}, column {other.column})"
    raise ScriptError(message, filename, tok.line, tok.column, str(tok))


def parse(text: str, filename: str = "<script>") -> Program:
    """The program a script's text describes; raises ScriptError (and only that) when it has none."""
    try:
        return _parse(text, filename)
    except ScriptError:
        raise
    except RecursionError:
        raise ScriptError("script nested too deeply", filename, 1, 1, "") from None
    except Exception as err:  # the promise is "nothing but ScriptError"; the tests check this stays unused
        raise ScriptError(f"cannot parse: {err}", filename, 1, 1, "") from None
