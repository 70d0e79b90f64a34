"""One registry of the names a configuration may use: aircraft, models, earths, maneuvers, outcomes.

Each name resolves to one constructor; a few old names are aliases of the
current one (``six_dof`` = ``six_dof_sequential``) and keep working.
``resolve`` raises a one-line ``ConfigError`` with the allowed names and a
close match.
"""

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

from .. import aircraft, controls, earth, models
from .._sweep import OUTCOMES as SWEEP_OUTCOMES
from ._keys import ConfigError, suggestion


@dataclass(frozen=True)
class Entry:
    """A registered name: ``make()`` returns the object (a class or a factory)."""

    name: str
    make: Callable[[], object]
    aliases: tuple[str, ...] = ()
    tags: frozenset[str] = field(default_factory=frozenset)
    help: str = ""


class Registry:
    """Names of one kind (``what``: ``"model"``), each an ``Entry``."""

    def __init__(self, what: str, entries: Callable[[], Iterable[Entry]]):
        self.what = what
        self._load = entries
        self._entries: dict[str, Entry] | None = None

    @property
    def entries(self) -> dict[str, Entry]:
        """``{name: Entry}`` by current name (loaded on first use: no import cycles)."""
        if self._entries is None:
            self._entries = {e.name: e for e in self._load()}
        return self._entries

    def names(self, tag: str | None = None) -> tuple[str, ...]:
        """The current names (with ``tag`` only, if given)."""
        return tuple(n for n, e in self.entries.items() if tag is None or tag in e.tags)

    def aliases(self) -> dict[str, str]:
        """``{old name: current name}``."""
        return {a: e.name for e in self.entries.values() for a in e.aliases}

    def __contains__(self, name) -> bool:
        return isinstance(name, str) and (name in self.entries or name in self.aliases())

    def resolve(self, name, where: str, tag: str | None = None) -> Entry:
        """The entry of ``name`` (a current name or an alias), else a ``ConfigError`` at ``where``.

        With ``tag``, only entries carrying it are allowed.
        """
        entry = self.entries.get(self.aliases().get(name, name)) if isinstance(name, str) else None
        allowed = self.names(tag)
        if entry is None or (tag is not None and tag not in entry.tags):
            listed = ", ".join(map(repr, allowed))
            raise ConfigError(
                f"{where}: {name!r} is not allowed; allowed values: {listed}"
                + suggestion(name, allowed)
            )
        return entry


def _aircraft():
    return [
        Entry("aerobatic", lambda: aircraft.aerobatic, help="the aerobatic aircraft of the paper"),
        Entry(
            "f16", lambda: aircraft.f16, tags=frozenset({"six_dof_only"}), help="Stevens & Lewis"
        ),
    ]


def _models():
    surfaces = frozenset({"six_dof", "flies_surfaces"})
    return [
        Entry("point_mass", lambda: models.PointMassQuaternion, help="aerodynamic quaternion"),
        Entry("point_mass_angles", lambda: models.PointMassAngles, help="flight-path angles"),
        Entry(
            "six_dof_sequential",
            lambda: models.SixDofSequential,
            aliases=("six_dof",),
            tags=surfaces,
            help="sequential 6-DoF",
        ),
        Entry("six_dof_reference", lambda: models.SixDofReference, tags=surfaces),
    ]


def _earths():
    return [Entry("flat", lambda: earth.FlatEarth), Entry("wgs84", lambda: earth.WGS84)]


def _maneuvers():
    def guidance(name):
        return lambda: getattr(controls, name)

    names = ("half_cuban_eight", "loop", "vertical_climb_with_roll")
    return [
        *(Entry(n, guidance(n)) for n in names),
        Entry("level", lambda: None, tags=frozenset({"trim"})),
    ]


def _outcomes():
    return [Entry(name, lambda name=name: SWEEP_OUTCOMES[name]) for name in SWEEP_OUTCOMES]


AIRCRAFT = Registry("aircraft", _aircraft)
MODELS = Registry("model", _models)
EARTHS = Registry("earth", _earths)
MANEUVERS = Registry("maneuver", _maneuvers)
OUTCOMES = Registry("outcome", _outcomes)
