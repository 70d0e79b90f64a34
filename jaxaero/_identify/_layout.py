"""θ, the vector of fitted numbers: which parameter each element is, and its start values.

The model parameters come first, entry by entry (``_params.resolve``), then the steady
wind and the initial-state offsets.
"""

from typing import NamedTuple

import numpy as np

from ._data import initial_signals
from ._params import INITIAL_STATE_SCALES, WIND_NAMES, Entry, leaf_values, resolve


class Layout(NamedTuple):
    """Where every fitted number sits in θ: the model entries' unknowns, in order
    (``offsets[k]``: where entry ``k``'s start), then the ``extra`` wind and initial-state
    parameters; ``names``: θ's elements by name."""

    entries: list[Entry]
    offsets: list[int]
    extra: list[str]
    names: list[str]

    def index(self) -> tuple:
        """``IdentificationResult.param_index``."""
        out = []
        for e in self.entries:
            out += [(e.key, i) for i in e.first_positions()]
        return tuple(out + [(n, 0) for n in self.extra])

    def by_key(self, theta) -> dict:
        """θ (p,) as a dict key → value (a float, or an array of the selection's shape)."""
        theta = np.asarray(theta, float)
        out = {
            e.key: e.arrange(theta[o : o + len(e.elements)])
            for e, o in zip(self.entries, self.offsets, strict=True)
        }
        n = sum(len(e.elements) for e in self.entries)
        out.update({name: float(theta[n + i]) for i, name in enumerate(self.extra)})
        return out

    def positions(self, key: str) -> list[int]:
        """The positions in θ of the key's elements (per selected element, flattened)."""
        for e, o in zip(self.entries, self.offsets, strict=True):
            if e.key == key:
                return [o + t for t in e.take]
        n = sum(len(e.elements) for e in self.entries)
        return [n + self.extra.index(key)]


def layout_of(model, params, logs, estimate_wind, estimate_initial_state) -> Layout:
    """The layout of θ for ``params`` and the steady wind and initial-state offsets asked for."""
    entries, extra = resolve(model, params, estimate_wind=estimate_wind)
    if estimate_wind:
        extra += [w for w in WIND_NAMES if w not in extra]
    if estimate_initial_state:
        used = initial_signals(model)
        suffix = (lambda k: "") if len(logs) == 1 else (lambda k: f"_log{k}")
        extra += [
            f"initial_{s}{suffix(k)}"
            for k in range(len(logs))
            for s in INITIAL_STATE_SCALES
            if s in used
        ]
    if not entries and not extra:
        raise ValueError(
            "identify: params is empty; name what to fit, e.g. "
            "params=['Cm_alpha', 'Cm_q', 'aircraft.aero.Cm_de']."
        )
    sizes = [len(e.elements) for e in entries]
    offsets = [int(o) for o in np.concatenate([[0], np.cumsum(sizes)])[: len(entries)]]
    names = [n for e in entries for n in e.element_names()] + list(extra)
    return Layout(entries, offsets, list(extra), names)


def start_values(model, layout: Layout, initial) -> np.ndarray:
    """θ at the start: the model's values (or ``initial``'s), zero for the steady wind and
    the initial-state offsets."""
    theta = np.concatenate(
        [leaf_values(model, e) for e in layout.entries] + [np.zeros(len(layout.extra))]
    )
    if initial is None:
        return theta
    keys = list(layout.by_key(theta))
    unknown = [k for k in initial if k not in keys and k not in layout.names]
    if unknown:
        raise ValueError(
            f"identify(initial=...): {unknown} are not among the fitted params; use the keys "
            f"{keys} or the elements {layout.names}."
        )
    for key, value in initial.items():
        if key in layout.names:
            theta[layout.names.index(key)] = float(value)
            continue
        where = layout.positions(key)
        try:
            values = np.broadcast_to(np.asarray(value, float).reshape(-1), (len(where),))
        except ValueError:
            raise ValueError(
                f"identify(initial=...): {key!r} needs {len(where)} value(s); got {np.size(value)}."
            ) from None
        theta[where] = values  # a symmetric leaf's mirrored element: the last one written
    return theta
