"""Ready-made point-mass manoeuvres: schedules of α, roll rate and throttle."""

import numpy as np

from ..models import PointMassInputs
from ._base import Schedule


def _breakpoints(points, throttle) -> Schedule:
    """Schedule from ``(time, alpha, roll_rate)`` breakpoints."""
    times, alpha, roll = (np.array(c, dtype=float) for c in zip(*points, strict=True))
    return Schedule(times, PointMassInputs(alpha=alpha, roll_rate=roll, throttle=throttle))


def loop(
    *,
    start: float = 2.0,
    pull_alpha: float = 0.2,
    pull_time: float = 13.97,
    level_alpha: float = 0.038,
    ramp: float = 0.5,
    throttle: float = 1.0,
) -> Schedule:
    """A loop for the point-mass models: level, pull at constant α through 360°, level.

    α is ``level_alpha`` until ``start`` s, ramps in ``ramp`` s to
    ``pull_alpha`` (rad), holds it for ``pull_time`` s and ramps back. The
    defaults fly a full inside loop with ``jaxaero.aircraft.aerobatic()``
    entered level at 90 m/s and 1 000 m (flat Earth, still air): 5.1 g at
    the bottom, 300 m high, 43 m/s over the top; the path passes the vertical
    twice and ends level on the entry course (checked in the tests). Other
    aircraft or speeds need other times.
    """
    t1 = start + ramp
    t2 = t1 + pull_time
    return _breakpoints(
        [
            (0.0, level_alpha, 0.0),
            (start, level_alpha, 0.0),
            (t1, pull_alpha, 0.0),
            (t2, pull_alpha, 0.0),
            (t2 + ramp, level_alpha, 0.0),
        ],
        throttle,
    )


def half_cuban_eight(
    *,
    start: float = 2.0,
    pull_alpha: float = 0.2,
    pull_time: float = 8.4,
    roll_time: float = 1.5,
    pull_out_time: float = 2.14,
    level_alpha: float = 0.038,
    ramp: float = 0.5,
    throttle: float = 1.0,
) -> Schedule:
    """A Half-Cuban Eight for the point-mass models.

    Pull up through about five eighths of a loop to a 45° down line inverted,
    unload (α = 0) and half-roll upright at π/``roll_time`` rad/s about the
    velocity vector, then pull out to level flight on the reverse course.
    Defaults tuned for ``jaxaero.aircraft.aerobatic()`` entered level at
    90 m/s and 1 000 m (flat Earth, still air); the tests check the reversal
    of course and the roll back upright.
    """
    roll_rate = np.pi / roll_time
    edge = 0.1  # s, roll-rate onset and stop
    t1 = start + ramp
    t2 = t1 + pull_time
    t3 = t2 + ramp  # unloaded on the down line
    t4 = t3 + roll_time + edge  # roll finished
    t5 = t4 + ramp
    t6 = t5 + pull_out_time
    return _breakpoints(
        [
            (0.0, level_alpha, 0.0),
            (start, level_alpha, 0.0),
            (t1, pull_alpha, 0.0),
            (t2, pull_alpha, 0.0),
            (t3, 0.0, 0.0),
            (t3 + edge, 0.0, roll_rate),
            (t4 - edge, 0.0, roll_rate),
            (t4, 0.0, 0.0),
            (t5, pull_alpha, 0.0),
            (t6, pull_alpha, 0.0),
            (t6 + ramp, level_alpha, 0.0),
        ],
        throttle,
    )


def vertical_climb_with_roll(
    *,
    start: float = 2.0,
    pull_alpha: float = 0.2,
    pull_time: float = 3.29,
    roll_time: float = 2.0,
    hold_time: float = 0.5,
    level_alpha: float = 0.038,
    ramp: float = 0.5,
    throttle: float = 1.0,
) -> Schedule:
    """Pull to a vertical line, unload (α = 0) and roll 360° about the velocity vector.

    Defaults tuned for ``jaxaero.aircraft.aerobatic()`` entered level at 90 m/s
    (flat Earth, still air): the path is vertical (γ ≈ 90°) when the roll starts;
    the schedule ends ``hold_time`` s after the roll, still climbing (the exit
    is the user's: append a push-over or a stall turn).
    """
    roll_rate = 2.0 * np.pi / roll_time
    edge = 0.1
    t1 = start + ramp
    t2 = t1 + pull_time
    t3 = t2 + ramp
    t4 = t3 + roll_time + edge
    return _breakpoints(
        [(0.0, level_alpha, 0.0), (start, level_alpha, 0.0), (t1, pull_alpha, 0.0),
         (t2, pull_alpha, 0.0), (t3, 0.0, 0.0), (t3 + edge, 0.0, roll_rate),
         (t4 - edge, 0.0, roll_rate), (t4, 0.0, 0.0), (t4 + hold_time, 0.0, 0.0)],
        throttle,
    )  # fmt: skip
