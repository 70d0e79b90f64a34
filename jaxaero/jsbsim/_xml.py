"""XML reading for JSBSim files: an element tree that remembers file and line, and units.

`xml.etree.ElementTree` drops line numbers, and every error of `jaxaero.jsbsim` names the
file, the element and its line; so files are read with `xml.parsers.expat` into `Node`s
(as `jaxaero.daveml` does). No external entity or DTD is fetched.

Units: JSBSim converts every ``unit=`` attribute to its own internal units (ft, in for
locations, lbs, slug ft², rad, ft², ...) with its own conversion table
(``FGXMLElement.cpp``); `convert` does the same with the same factors, so that numbers read
here are the numbers JSBSim itself flies.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
import xml.parsers.expat
from pathlib import Path

_SPLIT = re.compile(r"[\s,]+")


@dataclasses.dataclass
class Node:
    """One XML element: name, attributes, text, children, and where it is (file, line)."""

    tag: str
    attrib: dict[str, str]
    file: str
    line: int
    children: list[Node] = dataclasses.field(default_factory=list)
    text: str = ""
    tail: str = ""

    def find(self, tag: str) -> Node | None:
        for child in self.children:
            if child.tag == tag:
                return child
        return None

    def findall(self, tag: str) -> list[Node]:
        return [child for child in self.children if child.tag == tag]

    def inner_text(self) -> str:
        """All character data directly inside this element (children's own text excluded)."""
        return self.text + "".join(child.tail for child in self.children)

    @property
    def where(self) -> str:
        """``'<file>', line <n>, <tag>``: the prefix of every error about this element."""
        return f"{self.file!r}, line {self.line}, <{self.tag}>"


def fail(node: Node, message: str) -> ValueError:
    """A one-line ``ValueError`` naming the file, the line and the element."""
    return ValueError(f"{node.where}: {message}")


def read_xml(path: str | os.PathLike, what: str = "JSBSim file") -> Node:
    """Parse the XML file at ``path`` into its root ``Node`` (comments dropped)."""
    file = os.fspath(path)
    p = Path(file)
    if not p.is_file():
        raise ValueError(f"{what} {file!r} does not exist or is not a file; check the path.")
    parser = xml.parsers.expat.ParserCreate()
    stack: list[Node] = []
    roots: list[Node] = []

    def start(name: str, attrs: dict[str, str]) -> None:
        node = Node(name, dict(attrs), file, parser.CurrentLineNumber)
        (stack[-1].children if stack else roots).append(node)
        stack.append(node)

    def end(name: str) -> None:
        stack.pop()

    def chars(data: str) -> None:
        if stack:
            top = stack[-1]
            if top.children:
                top.children[-1].tail += data
            else:
                top.text += data

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.CharacterDataHandler = chars
    try:
        parser.Parse(p.read_bytes(), True)
    except xml.parsers.expat.ExpatError as e:
        raise ValueError(
            f"{file!r}, line {e.lineno}, column {e.offset + 1}: malformed XML "
            f"({xml.parsers.expat.ErrorString(e.code)}); fix the XML syntax there."
        ) from None
    return roots[0]


def numbers(node: Node) -> list[float]:
    """The blank- or comma-separated numbers inside ``node``."""
    out = []
    for token in _SPLIT.split(node.inner_text().strip()):
        if token:
            try:
                out.append(float(token))
            except ValueError:
                raise fail(node, f"holds {token!r}, which is not a number.") from None
    return out


def number(node: Node) -> float:
    """The one number inside ``node``."""
    values = numbers(node)
    if len(values) != 1:
        raise fail(node, f"must hold one number; it holds {len(values)}.")
    return values[0]


# JSBSim's conversion table (FGXMLElement.cpp): factor from unit to JSBSim's internal unit.
_M_FT = 3.2808399
_LBS_KG = 0.45359237
_SLUG_KG = 14.59390
_TO_INTERNAL = {
    # lengths -> FT
    "FT": ("FT", 1.0),
    "M": ("FT", _M_FT),
    "CM": ("FT", 0.032808399),
    "KM": ("FT", 3280.8399),
    "IN": ("FT", 1.0 / 12.0),
    # areas -> FT2
    "FT2": ("FT2", 1.0),
    "M2": ("FT2", _M_FT * _M_FT),
    "CM2": ("FT2", 0.032808399**2),
    "IN2": ("FT2", 1.0 / 144.0),
    # weights -> LBS
    "LBS": ("LBS", 1.0),
    "KG": ("LBS", 1.0 / _LBS_KG),
    "SLUG": ("LBS", _SLUG_KG / _LBS_KG),
    # inertia -> SLUG*FT2
    "SLUG*FT2": ("SLUG*FT2", 1.0),
    "KG*M2": ("SLUG*FT2", 1.0 / 1.35594),
    # angles -> RAD
    "RAD": ("RAD", 1.0),
    "DEG": ("RAD", math.pi / 180.0),
}


def convert(value: float, node: Node, to: str) -> float:
    """``value`` of ``node`` (with its ``unit=``, default ``to``) in JSBSim's unit ``to``
    (``FT``, ``IN``, ``FT2``, ``LBS``, ``SLUG*FT2``, ``RAD``), with JSBSim's factors."""
    unit = node.attrib.get("unit", "").strip().upper()
    if not unit or unit == to:
        return value
    if to == "IN":
        return convert(value, node, "FT") * 12.0
    if unit not in _TO_INTERNAL or _TO_INTERNAL[unit][0] != to:
        known = sorted(u for u, (t, _) in _TO_INTERNAL.items() if t == ("FT" if to == "IN" else to))
        raise fail(node, f"unit={unit!r} cannot be converted to {to}; use one of {known}.")
    return value * _TO_INTERNAL[unit][1]


def value_in(parent: Node, tag: str, to: str, default: float | None = None) -> float | None:
    """The number in ``parent``'s child ``tag``, converted to ``to`` (``default`` if absent)."""
    node = parent.find(tag)
    if node is None:
        return default
    return convert(number(node), node, to)


def triplet(node: Node, to: str) -> tuple[float, float, float]:
    """A ``<location>``-style element's ``<x>``, ``<y>``, ``<z>`` in unit ``to``."""
    out = []
    for axis in "xyz":
        child = node.find(axis)
        value = 0.0 if child is None else number(child)
        out.append(convert(value, node, to))
    return tuple(out)
