"""One validator for TOML tables: a small declarative schema per table.

A schema is ``{key: Key(...)}``. ``check(raw, schema, where)`` returns the
table with defaults filled in and numbers normalised (an integer given for a
float key becomes a float), or raises ``ConfigError``: one line naming the
key path (``sweep.n``, ``wind.gust.length``) and the fix, e.g.

    sweep.save_paths: must be true or false (a TOML boolean, without quotes); got the string
    'false'
    sweep.samples: unknown key; allowed: n, seed, ...; did you mean 'n'?

Kinds: ``"bool"``, ``"int"`` (not a float, not a boolean), ``"float"`` (an
int or a float, not a boolean), ``"str"``, ``"table"`` (optionally with a
nested ``schema``), ``"list"`` (optionally with ``items``: a kind or a
schema for each element) and ``"any"`` (leave it to ``convert``).
"""

import codecs
import copy
import difflib
import math
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

#: ``Key(default=REQUIRED)``: the key must be given.
REQUIRED = object()


class ConfigError(ValueError):
    """A configuration error: one line, naming the key path and the fix."""


def join(where: str, key: str) -> str:
    """The key path ``where.key`` (``key`` at the top level)."""
    return f"{where}.{key}" if where else key


def suggestion(name: str, allowed) -> str:
    """``"; did you mean 'length'?"`` for a close match among ``allowed``, else ``""``."""
    match = difflib.get_close_matches(str(name), [str(a) for a in allowed], n=1, cutoff=0.6)
    return f"; did you mean {match[0]!r}?" if match else ""


def shown(value) -> str:
    """A value for an error message, saying its TOML type where that is the problem."""
    if isinstance(value, str):
        return f"the string {value!r}"
    if isinstance(value, bool):
        return f"the boolean {'true' if value else 'false'}"
    if isinstance(value, Mapping):
        return "a table"
    if isinstance(value, list | tuple):
        return f"the list {list(value)!r}"
    return repr(value)


_EXPECTED = {
    "bool": "must be true or false (a TOML boolean, without quotes)",
    "int": "must be an integer (e.g. 1000, without a decimal point or quotes)",
    "float": "must be a number",
    "str": "must be a string (in quotes)",
    "table": "must be a table ([section] with key = value lines, or {key = value, ...})",
    "list": "must be a list ([a, b, ...])",
}


def _of_kind(value, kind: str) -> bool:
    if kind == "bool":
        return isinstance(value, bool)
    if kind == "int":
        return isinstance(value, int) and not isinstance(value, bool)
    if kind == "float":
        return isinstance(value, int | float) and not isinstance(value, bool)
    if kind == "str":
        return isinstance(value, str)
    if kind == "table":
        return isinstance(value, Mapping)
    if kind == "list":
        return isinstance(value, list | tuple)
    return True


@dataclass(frozen=True)
class Key:
    """One key of a table.

    **Arguments:**

    - ``kind``: ``"bool"``, ``"int"``, ``"float"``, ``"str"``, ``"table"``,
      ``"list"`` or ``"any"``.
    - ``default``: the value when the key is absent; ``REQUIRED`` (default):
      it must be given; ``None``: optional without a value.
    - ``choices``: the allowed values (a tuple, or a registry with
      ``resolve(name, where)``); for a list, of each element.
    - ``what``: names a choice in messages (``unknown outcome 'x'``).
    - ``positive``: numbers must be > 0. ``finite``: floats must be finite.
    - ``schema``: for a table, the schema of its keys.
    - ``items``: for a list, the kind or schema of each element.
    - ``convert``: ``convert(value, where) -> value`` after the checks (raise
      ``ValueError`` naming ``where``).
    - ``help``: appended to type errors (e.g. the unit).
    """

    kind: str = "any"
    default: Any = REQUIRED
    choices: Any = None
    what: str | None = None
    positive: bool = False
    finite: bool = True
    schema: Mapping[str, "Key"] | None = None
    items: Any = None
    convert: Callable[[Any, str], Any] | None = None
    help: str = ""


def _type_error(where: str, kind: str, value, help: str = "") -> ConfigError:
    extra = f" ({help})" if help else ""
    return ConfigError(f"{where}: {_EXPECTED[kind]}{extra}; got {shown(value)}")


def _choice(value, key: Key, where: str):
    choices = key.choices
    if value in choices:  # a tuple, or a registry (current names and aliases)
        return value
    allowed = choices.names() if hasattr(choices, "names") else tuple(choices)
    listed = ", ".join(map(repr, allowed))
    aliases = choices.aliases() if hasattr(choices, "aliases") else {}
    if aliases:
        listed += " (old names: " + ", ".join(f"{a!r} = {n!r}" for a, n in aliases.items()) + ")"
    if key.what:
        message = f"{where}: unknown {key.what} {value!r}; allowed: {listed}"
    else:
        message = f"{where}: {value!r} is not allowed; allowed values: {listed}"
    raise ConfigError(message + suggestion(value, allowed))


def value(raw, key: Key, where: str):
    """One checked value (``raw`` given at ``where``)."""
    if not _of_kind(raw, key.kind):
        raise _type_error(where, key.kind, raw, key.help)
    if key.kind == "float":
        raw = float(raw)
        if key.finite and not math.isfinite(raw):
            raise ConfigError(f"{where}: must be finite; got {raw!r}")
    if key.kind in ("int", "float") and key.positive and not raw > 0:
        raise ConfigError(f"{where}: must be positive; got {raw!r}")
    if key.kind == "table" and key.schema is not None:
        raw = check(raw, key.schema, where)
    if key.kind == "list" and key.items is not None:
        raw = [_element(x, key, f"{where}[{i}]") for i, x in enumerate(raw)]
    elif key.choices is not None:
        raw = _choice(raw, key, where)
    if key.convert is not None:
        raw = key.convert(raw, where)
    return raw


def _element(x, key: Key, where: str):
    if isinstance(key.items, Mapping):
        return value(x, Key("table", schema=key.items), where)
    element = Key(key.items, choices=key.choices, what=key.what, positive=key.positive)
    return value(x, element, where)


def check(raw, schema: Mapping[str, Key], where: str = "") -> dict:
    """The table ``raw`` checked against ``schema``, with defaults filled in.

    **Arguments:**

    - ``raw``: the parsed table (a dict from ``tomllib``).
    - ``schema``: ``{key: Key(...)}``, in the order keys are listed in messages.
    - ``where``: the table's key path (``"sweep"``, ``"wind.gust"``; ``""`` at
      the top level).

    **Returns:** ``{key: value}`` for every key of ``schema`` that is given or
    has a default other than ``REQUIRED``, in schema order.

    Raises ``ConfigError`` (a ``ValueError``) for the first problem: not a
    table, an unknown key (with a close match), missing keys, a value of the
    wrong type (naming the key and the type expected), or one that breaks
    ``positive`` / ``finite`` / ``choices``.
    """
    if not isinstance(raw, Mapping):
        raise _type_error(where or "top level", "table", raw)
    for k in raw:
        if k not in schema:
            raise ConfigError(
                f"{join(where, k)}: unknown key; allowed: {', '.join(schema)}"
                + suggestion(k, schema)
            )
    missing = [k for k, key in schema.items() if key.default is REQUIRED and k not in raw]
    if missing:
        raise ConfigError(f"{where or 'top level'}: missing key(s) {', '.join(missing)}")
    out = {}
    for k, key in schema.items():
        if k in raw:
            out[k] = value(raw[k], key, join(where, k))
        elif key.kind == "table" and key.schema is not None and key.default is not None:
            out[k] = check(key.default, key.schema, join(where, k))
        elif key.default is not REQUIRED:
            out[k] = copy.deepcopy(key.default)
    return out


def each(kind: str) -> Callable[[Any, str], dict]:
    """A ``convert`` for a table of free keys (``{alpha = "deg", q = "deg/s"}``): each value
    checked as ``kind`` and named ``where.key`` in errors."""

    def convert(table, where):
        return {k: value(v, Key(kind), join(where, k)) for k, v in table.items()}

    return convert


def prefixed(where: str, error: ValueError) -> ConfigError:
    """A constructor's ``ValueError`` as a ``ConfigError`` at ``where``."""
    return ConfigError(f"{where}: {error}")


def read_toml(path, what: str = "configuration", needs: str = "", empty_ok: bool = False) -> dict:
    """The TOML file at ``path``, parsed, or a one-line ``ConfigError`` naming it and the
    fix: missing, empty (``needs``: what the file should hold, for the message; an empty
    file is ``{}`` if ``empty_ok``), not UTF-8 (TOML files are UTF-8; a UTF-8 byte-order
    mark is accepted), or not valid TOML.

    Shared by every TOML reader (``jaxaero fit``'s configuration, the sweep scenario).
    """
    path = Path(path)
    where = str(path)
    if not path.is_file():
        raise ConfigError(f"no such {what} file {where!r}.")
    raw = path.read_bytes()
    if not raw.strip():
        if empty_ok:
            return {}
        extra = f"; it needs {needs}" if needs else ""
        raise ConfigError(f"{where!r} is empty{extra}.")
    if raw[:2] in (codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE):
        raise ConfigError(f"{where!r} is UTF-16 text; TOML files are UTF-8: save it as UTF-8.")
    try:
        text = raw.decode("utf-8").removeprefix("\ufeff")
    except UnicodeDecodeError as e:
        before = raw[: e.start]
        line, column = before.count(b"\n") + 1, e.start - (before.rfind(b"\n") + 1) + 1
        raise ConfigError(
            f"{where!r} is not UTF-8 text: byte 0x{raw[e.start]:02x} at line {line}, column "
            f"{column} cannot be decoded; TOML files are UTF-8: save it as UTF-8."
        ) from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{where!r} is not valid TOML: {e}.") from None
