"""A small, safe expression language for batch gates (``--fail-if``).

Grammar (no ``eval``; every name is a result field)::

    expr    := or
    or      := and ("or" and)*
    and     := not ("and" not)*
    not     := "not" not | cmp
    cmp     := sum (("<" | "<=" | ">" | ">=" | "==" | "!=") sum)?
    sum     := product (("+" | "-") product)*
    product := unary (("*" | "/") unary)*
    unary   := "-" unary | atom
    atom    := NUMBER | FIELD | STRING | "abs" "(" expr ")" | "(" expr ")"

``FIELD`` is a dotted name such as ``karnopp_ls.Fc_neg`` or ``karnopp_ls.Fc_neg.hi`` (the
upper end of its interval); ``STRING`` is quoted (``karnopp_ls.status != "ok"``).
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from fricq.errors import UsageError

__all__ = ["Gate", "GateError", "parse_gate"]

_TOKEN = re.compile(
    r"\s*(?:(?P<num>\d+(?:\.\d*)?(?:[eE][+-]?\d+)?|\.\d+(?:[eE][+-]?\d+)?)"
    r"|(?P<str>\"[^\"]*\"|'[^']*')"
    r"|(?P<name>[A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z_][A-Za-z0-9_]*)*)"
    r"|(?P<op><=|>=|==|!=|[<>+\-*/()]))"
)
_KEYWORDS = {"and", "or", "not", "abs"}
_COMPARE: dict[str, Callable[[Any, Any], bool]] = {
    "<": lambda a, b: a < b, "<=": lambda a, b: a <= b, ">": lambda a, b: a > b,
    ">=": lambda a, b: a >= b, "==": lambda a, b: a == b, "!=": lambda a, b: a != b,
}


class GateError(UsageError):
    """A gate that cannot be parsed, or evaluated on a result row."""


Node = tuple[Any, ...]


def _tokenize(text: str) -> list[tuple[str, str]]:
    tokens, pos = [], 0
    while pos < len(text):
        if text[pos:].strip() == "":
            break
        m = _TOKEN.match(text, pos)
        if m is None or m.end() == pos:
            msg = f"cannot read {text[pos:].strip()!r} in {text!r}"
            raise GateError(msg, key="--fail-if")
        kind = m.lastgroup or ""
        value = m.group(kind)
        if kind == "name" and value in _KEYWORDS:
            kind = "kw"
        tokens.append((kind, value))
        pos = m.end()
    return tokens


class _Parser:
    def __init__(self, text: str) -> None:
        self.text = text
        self.tokens = _tokenize(text)
        self.k = 0

    def peek(self) -> tuple[str, str] | None:
        return self.tokens[self.k] if self.k < len(self.tokens) else None

    def take(self, value: str | None = None) -> tuple[str, str]:
        tok = self.peek()
        if tok is None or (value is not None and tok[1] != value):
            want = f"{value!r}" if value else "more"
            got = f"{tok[1]!r}" if tok else "the end"
            msg = f"expected {want}, found {got} in {self.text!r}"
            raise GateError(msg, key="--fail-if")
        self.k += 1
        return tok

    def parse(self) -> Node:
        node = self.or_()
        extra = self.peek()
        if extra is not None:
            msg = f"unexpected {extra[1]!r} in {self.text!r}"
            raise GateError(msg,
                            key="--fail-if")
        return node

    def or_(self) -> Node:
        node = self.and_()
        while self.peek() == ("kw", "or"):
            self.take()
            node = ("or", node, self.and_())
        return node

    def and_(self) -> Node:
        node = self.not_()
        while self.peek() == ("kw", "and"):
            self.take()
            node = ("and", node, self.not_())
        return node

    def not_(self) -> Node:
        if self.peek() == ("kw", "not"):
            self.take()
            return ("not", self.not_())
        return self.cmp()

    def cmp(self) -> Node:
        node = self.sum()
        tok = self.peek()
        if tok is not None and tok[1] in _COMPARE:
            self.take()
            node = ("cmp", tok[1], node, self.sum())
        return node

    def sum(self) -> Node:
        node = self.product()
        while (tok := self.peek()) is not None and tok[1] in "+-" and tok[0] == "op":
            self.take()
            node = ("arith", tok[1], node, self.product())
        return node

    def product(self) -> Node:
        node = self.unary()
        while (tok := self.peek()) is not None and tok[1] in "*/" and tok[0] == "op":
            self.take()
            node = ("arith", tok[1], node, self.unary())
        return node

    def unary(self) -> Node:
        if self.peek() == ("op", "-"):
            self.take()
            return ("neg", self.unary())
        return self.atom()

    def atom(self) -> Node:
        kind, value = self.take()
        if kind == "num":
            return ("num", float(value))
        if kind == "str":
            return ("str", value[1:-1])
        if kind == "name":
            return ("field", value)
        if kind == "kw" and value == "abs":
            self.take("(")
            inner = self.or_()
            self.take(")")
            return ("abs", inner)
        if value == "(":
            inner = self.or_()
            self.take(")")
            return inner
        msg = f"unexpected {value!r} in {self.text!r}"
        raise GateError(msg, key="--fail-if")


def _fields(node: Node) -> list[str]:
    if node[0] == "field":
        return [node[1]]
    return [f for child in node[1:] if isinstance(child, tuple) for f in _fields(child)]


@dataclass(frozen=True, slots=True)
class Gate:
    """A parsed ``--fail-if`` expression; :meth:`fails` evaluates it on a result row."""

    text: str
    tree: Node

    @property
    def fields(self) -> tuple[str, ...]:
        """Result fields the gate reads."""
        return tuple(dict.fromkeys(_fields(self.tree)))

    def fails(self, row: Mapping[str, Any]) -> bool:
        """True when the expression holds for `row` (the gate fails).

        Raises
        ------
        GateError
            If a field is missing or not a number where one is needed.
        """
        return bool(self._eval(self.tree, row))

    def _eval(self, node: Node, row: Mapping[str, Any]) -> Any:
        op = node[0]
        if op == "num" or op == "str":
            return node[1]
        if op == "field":
            if node[1] not in row or row[node[1]] is None:
                msg = f"field {node[1]!r} is not in this result"
                raise GateError(msg, key=self.text)
            return row[node[1]]
        if op == "not":
            return not self._eval(node[1], row)
        if op == "and":
            return self._eval(node[1], row) and self._eval(node[2], row)
        if op == "or":
            return self._eval(node[1], row) or self._eval(node[2], row)
        if op == "neg":
            return -self._number(node[1], row)
        if op == "abs":
            return abs(self._number(node[1], row))
        if op == "arith":
            a, b = self._number(node[2], row), self._number(node[3], row)
            if node[1] == "+":
                return a + b
            if node[1] == "-":
                return a - b
            if node[1] == "*":
                return a * b
            if b == 0:
                return math.copysign(math.inf, a) if a else math.nan
            return a / b
        a, b = self._eval(node[2], row), self._eval(node[3], row)
        if isinstance(a, str) != isinstance(b, str) and node[1] not in ("==", "!="):
            msg = f"cannot compare {a!r} with {b!r}"
            raise GateError(msg, key=self.text)
        return _COMPARE[node[1]](a, b)

    def _number(self, node: Node, row: Mapping[str, Any]) -> float:
        value = self._eval(node, row)
        if isinstance(value, bool) or not isinstance(value, int | float):
            msg = f"{value!r} is not a number"
            raise GateError(msg, key=self.text)
        return float(value)


def parse_gate(text: str) -> Gate:
    """Parse a ``--fail-if`` expression.

    Raises
    ------
    GateError
        If the text is not an expression of the grammar above.
    """
    if not text.strip():
        msg = "empty expression"
        raise GateError(msg, key="--fail-if")
    return Gate(text=text, tree=_Parser(text).parse())
