"""The signals ideal sensors read along a simulated flight (``FlightLog.from_trajectory``)."""

from typing import Any

import numpy as np

from ._signals import INPUTS, MEASUREMENTS

DEFAULT_SIGNALS: tuple[str, ...] = INPUTS + tuple(
    s
    for s in MEASUREMENTS
    if s not in ("north", "east", "down", "v_north", "v_east", "v_down")
    and not s.startswith("quat_")
)
"""An air-data, gyro, attitude and accelerometer suite plus a baro altitude (positions and
velocities only when asked for)."""


def trajectory_signals(trajectory, *, signals=None) -> dict[str, np.ndarray]:
    """The noise-free signals of ``trajectory`` by name (see ``FlightLog.from_trajectory``)."""
    tr = trajectory
    if np.ndim(tr.ts) != 1:
        raise ValueError(
            "FlightLog.from_trajectory takes one flight (ts of shape (n,)); got ts of shape "
            f"{np.shape(tr.ts)}. Index a batch first, e.g. jax.tree.map(lambda x: x[i], traj)."
        )
    available: dict[str, Any] = dict(
        airspeed=tr.airspeed,
        alpha=tr.alpha,
        beta=tr.beta,
        altitude=tr.altitude,
        throttle=tr.throttle,
    )
    for j, axis in enumerate(("north", "east", "down")):
        available[axis] = tr.position_n[:, j]
        available["v_" + axis] = tr.velocity_o[:, j]
    if tr.body_rates is not None:
        available.update(p=tr.body_rates[:, 0], q=tr.body_rates[:, 1], r=tr.body_rates[:, 2])
    if tr.euler is not None:
        available.update(yaw=tr.euler[:, 0], pitch=tr.euler[:, 1], roll=tr.euler[:, 2])
    for surface in ("elevator", "aileron", "rudder"):
        if hasattr(tr.inputs, surface):  # the deflections applied (after saturation)
            available[surface] = getattr(tr.inputs, surface)
    wanted = DEFAULT_SIGNALS if signals is None else tuple(signals)
    # The specific force of the model's own force evaluation, along the flight.
    f = tr.specific_force_b
    available.update(ax=f[:, 0], ay=f[:, 1], az=f[:, 2])
    if signals is None:
        return {k: np.asarray(available[k]) for k in wanted if k in available}
    missing = [s for s in wanted if s not in available]
    if missing:
        raise ValueError(
            f"FlightLog.from_trajectory: this trajectory gives no {missing}; it gives "
            f"{sorted(available)}."
        )
    return {k: np.asarray(available[k]) for k in wanted}
