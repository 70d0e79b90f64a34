"""`FlightLog`: measured flight data on one time base, in SI units, with validity masks.

A flight log is host-side data (plain NumPy float64 arrays), read once from a file and then
handed to identification (`jaxaero.identify`), which converts what it needs with
``jnp.asarray``. Readers for CSV, Parquet, JSBSim CSV output, PX4 ULog and ArduPilot
DataFlash files are the ``FlightLog.from_*`` class methods (`jaxaero/io/_readers.py`,
`jaxaero/io/_ulog.py`, `jaxaero/io/_dataflash.py`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from types import MappingProxyType
from typing import Any, NamedTuple

import numpy as np

from ._dataflash import read_dataflash_as
from ._readers import from_csv, from_dataframe, from_jsbsim_csv, from_parquet
from ._signals import INPUTS, MEASUREMENTS, SIGNALS
from ._simulated import trajectory_signals
from ._ulog import read_ulog_as
from ._units import SIGNAL_KINDS

_QUAT = ("quat_w", "quat_x", "quat_y", "quat_z")
_WRAPPED = ("roll", "yaw")  # angles on (-π, π]: interpolated along the shorter arc
_NAN_POLICIES = ("mask", "reject")


class EulerAngles(NamedTuple):
    """Roll, pitch, yaw (z-y-x Euler angles of ``q_OB``, rad) and where they are valid."""

    roll: np.ndarray
    pitch: np.ndarray
    yaw: np.ndarray
    mask: np.ndarray


def _readonly(x: np.ndarray) -> np.ndarray:
    x.setflags(write=False)
    return x


def _check_name(name: str) -> None:
    if name not in SIGNAL_KINDS:
        raise ValueError(
            f"Unknown signal name {name!r}. Allowed signal names are: inputs "
            f"{', '.join(INPUTS)}; measurements {', '.join(MEASUREMENTS)} (all in SI)."
        )


def _span(t: np.ndarray) -> str:
    return f"{float(t[0])!r}..{float(t[-1])!r}"


def _runs(flags: np.ndarray) -> list[tuple[int, int]]:
    """Index ranges ``[i0, i1)`` of the runs of True in a bool array."""
    padded = np.concatenate([[False], flags, [False]])
    edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
    return list(zip(edges[0::2].tolist(), edges[1::2].tolist(), strict=True))


class FlightLog:
    """Measured flight data: a strictly increasing time base and named signals, all in SI.

    **Arguments:**

    - `time`: 1-D array of sample times, s, finite and strictly increasing, at least two.
    - `signals`: dict signal name → 1-D array of ``len(time)`` values, in SI units (m, m/s,
      rad, rad/s, m/s², fraction). Names: inputs `INPUTS` (``elevator, aileron, rudder``
      in rad, ``throttle`` 0–1) and measurements `MEASUREMENTS` (``airspeed, alpha, beta,
      p, q, r, roll, pitch, yaw, north, east, down, ax, ay, az, v_north, v_east, v_down,
      altitude, quat_w, quat_x, quat_y, quat_z``).
    - `name`: a label (a file reader uses the file name).
    - `metadata`: free-form dict kept with the log (e.g. the source file, its units).
    - `nan_policy`: what to do with non-finite values (NaN, ±inf): ``"mask"`` (default)
      keeps them out of the data — ``log.mask[name]`` is False there and the value is set
      to 0, never interpolated; ``"reject"`` raises a `ValueError` naming the signal and
      the time span of its first gap.

    The arrays are float64 copies and read-only; every method returns a new `FlightLog`.
    """

    __slots__ = ("_time", "_signals", "_mask", "name", "metadata")

    def __init__(
        self,
        time: Any,
        signals: Mapping[str, Any],
        *,
        name: str = "",
        metadata: Mapping[str, Any] | None = None,
        nan_policy: str = "mask",
    ):
        if nan_policy not in _NAN_POLICIES:
            raise ValueError(f"nan_policy must be 'mask' or 'reject', got {nan_policy!r}.")
        t = np.array(time, dtype=np.float64)
        if t.ndim != 1 or t.size < 2:
            raise ValueError(
                f"time must be a 1-D array of at least two sample times (s), got shape {t.shape}."
            )
        if not np.all(np.isfinite(t)):
            i = int(np.flatnonzero(~np.isfinite(t))[0])
            raise ValueError(f"time[{i}] is {t[i]}: every time stamp must be finite.")
        dt = np.diff(t)
        if np.any(dt <= 0):
            i = int(np.flatnonzero(dt <= 0)[0]) + 1
            what = "duplicates" if dt[i - 1] == 0 else "is earlier than"
            raise ValueError(
                f"time must be strictly increasing: time[{i}] = {float(t[i])!r} s {what} "
                f"time[{i - 1}] = {float(t[i - 1])!r} s. Sort the log and drop repeated stamps "
                "(e.g. pandas drop_duplicates on the time column) before building a FlightLog."
            )
        if not isinstance(signals, Mapping):
            raise ValueError("signals must be a dict mapping signal names to 1-D arrays.")
        for key in signals:
            _check_name(key)
        values: dict[str, np.ndarray] = {}
        masks: dict[str, np.ndarray] = {}
        for key in SIGNALS:  # canonical order
            if key not in signals:
                continue
            x = np.array(signals[key], dtype=np.float64)
            if x.shape != t.shape:
                raise ValueError(
                    f"Signal {key!r} has shape {x.shape}; every signal must be 1-D with "
                    f"len(time) = {t.size} samples."
                )
            valid = np.isfinite(x)
            if not valid.all():
                if nan_policy == "reject":
                    i0, i1 = _runs(~valid)[0]
                    raise ValueError(
                        f"Signal {key!r} has non-finite values (NaN/inf) from "
                        f"t = {float(t[i0])!r} s to t = {float(t[i1 - 1])!r} s "
                        f"(samples {i0}..{i1 - 1}; "
                        f"{int((~valid).sum())} bad samples in all). Clean the data, or pass "
                        "nan_policy='mask' to keep the gaps out of the data with a mask."
                    )
                x[~valid] = 0.0
            values[key] = _readonly(x)
            masks[key] = _readonly(valid)
        self._time = _readonly(t)
        self._signals = MappingProxyType(values)
        self._mask = MappingProxyType(masks)
        self.name = str(name)
        self.metadata = dict(metadata) if metadata is not None else {}

    # --- readers ------------------------------------------------------------------------

    @classmethod
    def from_trajectory(
        cls,
        trajectory: Any,
        *,
        model: Any = None,
        controls: Any = None,
        wind: Any = None,
        signals: Iterable[str] | None = None,
        name: str = "",
    ) -> FlightLog:
        """What ideal sensors read along a simulated flight (a ``jaxaero.simulate`` result).

        Noise-free: add your sensor model to ``log.signals`` and build a new `FlightLog`
        (as ``examples/identify.py`` does). Default ``signals``: the surfaces and
        throttle actually applied (after saturation), airspeed, α, β, body rates, Euler
        angles, accelerometers ``ax, ay, az`` (body-axis specific force: the aerodynamic
        plus thrust force over mass, as ``identify`` predicts them) and altitude — those
        the trajectory provides. Positions and velocities (``north … v_down``) only when
        named. The accelerometers are the trajectory's ``specific_force_b`` (from the
        model's own force evaluation); ``model``, ``controls`` and ``wind`` are no longer
        needed (deprecated, ignored). Samples after a failed solve (``inf``) are masked.
        """
        if model is not None or controls is not None or wind is not None:
            import warnings

            warnings.warn(
                "FlightLog.from_trajectory: model=, controls= and wind= are no longer needed "
                "(the trajectory carries the specific force) and are ignored.",
                DeprecationWarning,
                stacklevel=2,
            )
        values = trajectory_signals(trajectory, signals=signals)
        return cls(np.asarray(trajectory.ts), values, name=name)

    @classmethod
    def from_dataframe(
        cls,
        df: Any,
        columns: Mapping[str, str] | None = None,
        units: Mapping[str, str] | None = None,
        **kwargs: Any,
    ) -> FlightLog:
        """A `FlightLog` from a `pandas.DataFrame`; arguments as for `from_csv`."""
        return from_dataframe(cls, df, columns, units, **kwargs)

    @classmethod
    def from_csv(
        cls,
        path: Any,
        columns: Mapping[str, str] | None = None,
        units: Mapping[str, str] | None = None,
        *,
        read_csv_kwargs: Mapping[str, Any] | None = None,
        **kwargs: Any,
    ) -> FlightLog:
        """Read a CSV file with one row per sample (`pandas.read_csv`).

        **Arguments:**

        - `path`: the file.
        - `columns`: signal name → column name. Default: every column whose name is a
          signal name (see `SIGNALS`). Given, exactly these signals are read. The time
          column is ``"time"`` unless mapped with ``columns={"time": ...}``.
        - `units`: signal name (or ``"time"``) → the unit it is stored in; default SI.
          Angles ``"deg"``/``"rad"``; rates ``"deg/s"``/``"rad/s"``; speeds ``"m/s"``,
          ``"ft/s"``, ``"kts"`` (also ``"kt"``, ``"knots"``), ``"km/h"``; lengths ``"m"``,
          ``"ft"``; specific force ``"m/s^2"``, ``"ft/s^2"``, ``"g"`` (9.80665 m/s²);
          time ``"s"``, ``"ms"``, ``"us"``; throttle ``"fraction"``, ``"percent"``/``"%"``;
          quaternion ``"1"``. A unit of the wrong kind for its signal is an error.
        - `read_csv_kwargs`: passed to `pandas.read_csv` (e.g. ``{"sep": ";"}``).
        - `**kwargs`: `name` (default: the file stem), `metadata`, `nan_policy`, as for
          `FlightLog`. Empty cells are NaN, handled by `nan_policy`.

        **Returns:** the `FlightLog`, with ``metadata["source"]``, ``["columns"]``,
        ``["units"]`` recording what was read.

        A file that is empty, not UTF-8 text (unless `read_csv_kwargs` gives its
        ``encoding``), not a well-formed table or with fewer than two rows of samples is a
        one-line ``ValueError`` naming the file and the fix.
        """
        return from_csv(cls, path, columns, units, read_csv_kwargs=read_csv_kwargs, **kwargs)

    @classmethod
    def from_parquet(
        cls,
        path: Any,
        columns: Mapping[str, str] | None = None,
        units: Mapping[str, str] | None = None,
        **kwargs: Any,
    ) -> FlightLog:
        """Read a Parquet file (`pandas.read_parquet` with pyarrow); arguments as `from_csv`."""
        return from_parquet(cls, path, columns, units, **kwargs)

    @classmethod
    def from_jsbsim_csv(
        cls,
        path: Any,
        columns: Mapping[str, str] | None = None,
        units: Mapping[str, str] | None = None,
        **kwargs: Any,
    ) -> FlightLog:
        """Read the CSV that JSBSim writes with an ``<output type="CSV">`` directive.

        JSBSim names the columns of its built-in groups in words with units (``<rates>``:
        ``P (deg/s)``; ``<velocities>``: ``V_{Total} (ft/s)``, ``V_{North} (ft/s)``,
        ``BodyAccel_X``; ``<aerosurfaces>``: ``Elevator Position (deg)``; ``<position>``:
        ``Altitude ASL (ft)``, ``Phi (deg)``, ``Q(1)_{LOCAL}``, ``Alpha (deg)``), and a
        ``<property>`` by its full path, ``/fdm/jsbsim/aero/alpha-rad`` (or by its
        ``caption``). The mapping (a named property wins over a group column):

        ==========================  ===================================================
        signal                      JSBSim column (unit converted to SI)
        ==========================  ===================================================
        time                        ``Time`` (s)
        elevator, rudder            ``fcs/{elevator,rudder}-pos-{rad,deg}``,
                                    ``{Elevator,Rudder} Position (deg)``
        aileron                     ½(right − left) of ``fcs/{left,right}-aileron-pos-*``
                                    or ``{Left,Right} Aileron Position (deg)``
        throttle                    ``fcs/throttle-pos-norm``
        airspeed                    ``velocities/vt-fps``, ``velocities/vtrue-kts``,
                                    ``V_{Total} (ft/s)`` (true airspeed)
        alpha, beta                 ``aero/{alpha,beta}-{rad,deg}``, ``{Alpha,Beta} (deg)``
        p, q, r                     ``velocities/{p,q,r}-rad_sec``, ``{P,Q,R} (deg/s)``
                                    (body rates relative to the Earth)
        roll, pitch, yaw            ``attitude/{phi,theta,psi}-{rad,deg}``,
                                    ``{Phi,Theta,Psi} (deg)``
        ax, ay, az                  ``BodyAccel_{X,Y,Z}`` (ft/s²: JSBSim's total
                                    non-gravitational force / mass, i.e. specific force)
        v_north, v_east, v_down     ``velocities/v-{north,east,down}-fps``,
                                    ``V_{North,East,Down} (ft/s)``
        altitude                    ``position/geod-alt-ft``, ``position/h-sl-ft``,
                                    ``Altitude ASL (ft)`` (h-sl: not geodetic height)
        quat_w .. quat_z            ``Q(1..4)_{LOCAL}`` (JSBSim's local-to-body
                                    quaternion, which is ``q_OB``, scalar first)
        ==========================  ===================================================

        JSBSim's surface signs are jaxaero's (positive trailing edge down; rudder
        trailing edge left). North/east/down positions are not read (JSBSim logs
        latitude/longitude). `columns`/`units` add or override signals (e.g. a property
        written under a caption); `**kwargs` as for `FlightLog`. If JSBSim was reset
        mid-file (a second header), only the first run is read.
        """
        return from_jsbsim_csv(cls, path, columns, units, **kwargs)

    @classmethod
    def from_ulog(
        cls,
        path: Any,
        *,
        rate: float | None = None,
        base_topic: str | None = None,
        surface_limits: Mapping[str, float] | None = None,
        instance: int = 0,
        max_gap_factor: float = 5.0,
        **kwargs: Any,
    ) -> FlightLog:
        """Read a PX4 ULog file (via `pyulog`) into a `FlightLog` on one time base.

        What it reads (the first topic listed that the file has, for each signal):

        - ``vehicle_attitude.q[0..3]`` → ``quat_w..quat_z`` (``q_OB``: FRD body to NED);
        - ``vehicle_angular_velocity.xyz[0..2]`` (else ``vehicle_attitude.rollspeed`` …) →
          ``p, q, r`` (rad/s);
        - ``vehicle_local_position.x, y, z, vx, vy, vz`` → ``north, east, down, v_north,
          v_east, v_down`` (m, m/s, from the local origin), and ``ref_alt − z`` → ``altitude``
          where the topic has ``ref_alt``;
        - ``airspeed_validated.true_airspeed_m_s`` (else ``airspeed.true_airspeed_m_s``) →
          ``airspeed``;
        - ``vehicle_acceleration.xyz`` (else ``sensor_combined.accelerometer_m_s2``) →
          ``ax, ay, az`` (body specific force, m/s²);
        - ``actuator_controls_0.control[3]`` → ``throttle``; ``control[0..2]`` (roll, pitch,
          yaw commands, −1..1) → ``aileron, elevator, rudder`` only with `surface_limits`
          (rad at full command): ``surface = −limit · control`` (PX4's positive roll, pitch,
          yaw commands are right wing down, nose up, nose right: right aileron, elevator
          trailing edge up and rudder trailing edge right, all negative in jaxaero's
          convention). ``actuator_outputs`` (PWM, mixer-specific) is not read.

        Timestamps are µs since boot and become s since boot. The time base is the
        timestamps of `base_topic` (default ``vehicle_attitude``, else the first topic read)
        or, with `rate` (Hz), a uniform grid from the first to the last sample of any topic.
        Every other topic is interpolated onto it as `FlightLog.resample` does (never across
        a NaN, nor across an interval longer than `max_gap_factor` × that topic's median
        interval); base times outside a topic's own span are masked for its signals.
        Repeated timestamps within a topic keep the first sample.

        **Arguments:**

        - `path`: the ``.ulg`` file.
        - `rate`, `base_topic`: the time base, as above.
        - `surface_limits`: dict ``{"elevator": rad, "aileron": rad, "rudder": rad}``, the
          deflection at full command of each surface to read.
        - `instance`: the multi-instance id of each topic to read (``multi_id``).
        - `name`, `metadata`, `nan_policy`: as for `FlightLog` (name defaults to the stem).

        **Returns:** the `FlightLog`; ``metadata["topics"]`` says which topic and field each
        signal came from, ``metadata["ulog_info"]`` holds the file's info messages,
        ``metadata["complete"]`` whether the whole file was read.

        A file that is no ULog (or too short to hold the 16-byte header) is a one-line
        ``ValueError`` naming it. A file cut short (it ends in the middle of a message:
        logging stopped, or an incomplete copy) or with corrupt data is read as far as it
        goes, with a `FlightLogWarning` naming the file and how much was read.
        """
        return read_ulog_as(
            cls,
            path,
            rate=rate,
            base_topic=base_topic,
            surface_limits=surface_limits,
            instance=instance,
            max_gap_factor=max_gap_factor,
            **kwargs,
        )

    @classmethod
    def from_dataflash(
        cls,
        path: Any,
        *,
        rate: float | None = None,
        base_message: str | None = None,
        surface_limits: Mapping[str, float] | None = None,
        instance: int = 0,
        max_gap_factor: float = 5.0,
        **kwargs: Any,
    ) -> FlightLog:
        """Read an ArduPilot DataFlash ``.bin`` log (via `pymavlink`) into a `FlightLog`.

        What it reads (the first message listed that the file has, for each signal; units
        as ArduPilot documents them, or as the file's own FMTU/UNIT/MULT messages declare):

        ======================  =========================================  ===============
        signal                  message.field                              logged in
        ======================  =========================================  ===============
        time                    ``TimeUS`` of each message                 µs since boot
        roll, pitch, yaw        ``ATT.Roll, Pitch, Yaw``                   deg (Yaw 0..360)
        p, q, r                 ``IMU.GyrX, GyrY, GyrZ``, else             rad/s
                                ``RATE.R, P, Y``                           deg/s
        alpha, beta             ``AOA.AOA, SSA``                           deg
        airspeed                ``ARSP.Airspeed × CTUN.E2T``               m/s
        ax, ay, az              ``IMU.AccX, AccY, AccZ``                   m/s²
        north, east, down       ``XKF1.PN, PE, PD``, else from             m
                                ``POS.Lat, Lng, Alt`` (see below)          deg, deg, m
        v_north, v_east,        ``XKF1.VN, VE, VD``, else                  m/s
        v_down                  ``GPS.Spd·cos(GCrs), Spd·sin(GCrs), VZ``   m/s, deg, m/s
        altitude                ``POS.Alt``, else ``GPS.Alt``, else        m
                                ``BARO.Alt``
        throttle                ``AETR.Thr / 100``                         % (−100..100)
        aileron, elevator,      ``−limit · AETR.Ail, Elev, Rudd / 4500``   ±4500 = full
        rudder                  (only with `surface_limits`)
        ======================  =========================================  ===============

        Everything becomes SI (rad, rad/s, m, m/s, m/s², s since boot); ``roll`` and
        ``yaw`` are wrapped to (−π, π]. Format-scaled fields (``c``/``C``/``e``/``E`` ×100,
        ``L`` ×10⁷, e.g. ``GPS.Alt`` in cm) are scaled as pymavlink does. Conventions:
        body axes FRD and NED, as jaxaero's. ``ATT`` is the AHRS attitude; ``IMU`` the raw
        gyro and accelerometer (specific force) of sensor `instance`; ``AOA``/``SSA`` are
        the AHRS's estimates from airspeed, wind and ground velocity (not a vane).
        ``ARSP.Airspeed`` is equivalent airspeed: it is multiplied by ArduPlane's
        ``CTUN.E2T`` (EAS-to-TAS ratio, interpolated onto the ARSP samples) to give true
        airspeed, and read as logged (``metadata["messages"]["airspeed"]`` says so) where
        the log has no ``CTUN.E2T``. Without ``XKF1``, ``north, east, down`` are
        ``POS``'s latitude, longitude and altitude relative to its first sample, on the
        tangent plane there (WGS84 meridian and prime-vertical radii; about 1 m off at
        2.5 km from it), with that origin in ``metadata["origin"]``. ``POS.Alt`` and
        ``GPS.Alt`` are above mean sea level; ``BARO.Alt`` (the last resort) is above the
        ground at the barometer's calibration. ``AETR`` (ArduPlane's pre-mixer outputs)
        is read for the surfaces only with `surface_limits` (rad at full command):
        ArduPilot's positive aileron, elevator and rudder commands are roll right, pitch
        up and yaw right (right aileron, elevator trailing edge up and rudder trailing edge
        right: all negative in jaxaero's convention), so ``surface = −limit · command /
        4500``. ``RCOU`` (servo PWM, which depends on each output's ``SERVOn_FUNCTION`` and
        its limits) is not read. A message missing from the log leaves its signals out.

        The time base is the ``TimeUS`` of `base_message` (default ``ATT``, else the first
        message read) or, with `rate` (Hz), a uniform grid from the first to the last
        sample of any message read. Every other message is interpolated onto it as
        `FlightLog.resample` does (never across a NaN, nor across an interval longer than
        `max_gap_factor` × that message's median interval); base times outside a
        message's own span are masked for its signals. Repeated stamps within a message
        keep the first sample.

        **Arguments:**

        - `path`: the ``.bin`` file.
        - `rate`, `base_message`: the time base, as above.
        - `surface_limits`: dict ``{"elevator": rad, "aileron": rad, "rudder": rad}``, the
          deflection at full command of each surface to read.
        - `instance`: the instance of each multi-instance message to read (``IMU.I``,
          ``GPS.I``, ``BARO.I``, ``ARSP.I``, ``XKF1.C``, or the field the file's FMTU marks).
        - `name`, `metadata`, `nan_policy`: as for `FlightLog` (name defaults to the stem).

        **Returns:** the `FlightLog`; ``metadata["messages"]`` says which message and field
        each signal came from, ``metadata["units"]`` the unit each was logged in,
        ``metadata["params"]`` the log's parameters (``PARM``), ``metadata["complete"]``
        whether the whole file was read.

        A missing file is a `FileNotFoundError`, a file that is no DataFlash ``.bin`` log
        (it does not start with an FMT message: bytes A3 95 80) or holds none of the
        messages read a one-line `ValueError`, both naming the file. A file cut short (it
        ends in the middle of a message) or with corrupt data is read as far as it goes,
        and a signal with no usable sample on the time base is kept (all masked), each
        with a `FlightLogWarning` naming the file. Needs pymavlink (``pip install
        "jaxaero[dataflash]"``).
        """
        return read_dataflash_as(
            cls,
            path,
            rate=rate,
            base_message=base_message,
            surface_limits=surface_limits,
            instance=instance,
            max_gap_factor=max_gap_factor,
            **kwargs,
        )

    # --- access -------------------------------------------------------------------------

    @property
    def time(self) -> np.ndarray:
        """Sample times, s, shape ``(n,)``."""
        return self._time

    @property
    def signals(self) -> dict[str, np.ndarray]:
        """Dict signal name → values (SI, 0 where masked; read-only arrays), canonical order."""
        return dict(self._signals)

    @property
    def mask(self) -> dict[str, np.ndarray]:
        """Dict signal name → bool array (read-only), True where the sample is valid."""
        return dict(self._mask)

    def __getitem__(self, name: str) -> np.ndarray:
        """The values of a signal (SI; 0 at masked samples, see `mask`)."""
        if name not in self._signals:
            _check_name(name)
            raise KeyError(
                f"Signal {name!r} is not in this log; it has {', '.join(self._signals)}."
            )
        return self._signals[name]

    def __contains__(self, name: object) -> bool:
        return name in self._signals

    def has(self, name: str) -> bool:
        """Whether signal `name` is in the log (an unknown name is a `ValueError`)."""
        _check_name(name)
        return name in self._signals

    @property
    def inputs(self) -> tuple[str, ...]:
        """The input signals present, in the order of `INPUTS`."""
        return tuple(k for k in INPUTS if k in self._signals)

    @property
    def measurements(self) -> tuple[str, ...]:
        """The measured (non-input) signals present, in the order of `MEASUREMENTS`."""
        return tuple(k for k in MEASUREMENTS if k in self._signals)

    def __len__(self) -> int:
        return self._time.size

    @property
    def duration(self) -> float:
        """Last minus first sample time, s."""
        return float(self._time[-1] - self._time[0])

    @property
    def sample_rate(self) -> float:
        """Median sample rate, Hz (1 / median sample interval)."""
        return float(1.0 / np.median(np.diff(self._time)))

    @property
    def euler(self) -> EulerAngles:
        """Roll, pitch, yaw (rad): the logged angles, or from the quaternion if only it is present.

        From the quaternion ``q_OB`` (``quat_w..quat_z``) with
        `jaxaero._frames.euler_from_quat` (z-y-x: ``q = q_z(yaw) ⊗ q_y(pitch) ⊗ q_x(roll)``),
        computed in float64. ``mask`` is True where all the angles used are valid.
        """
        if all(k in self._signals for k in ("roll", "pitch", "yaw")):
            m = self._mask["roll"] & self._mask["pitch"] & self._mask["yaw"]
            return EulerAngles(self["roll"], self["pitch"], self["yaw"], m)
        if not all(k in self._signals for k in _QUAT):
            raise ValueError(
                "log.euler needs roll, pitch and yaw, or the quaternion quat_w, quat_x, "
                f"quat_y, quat_z; this log has {', '.join(self._signals) or 'no signals'}."
            )
        import jax

        from .._frames import euler_from_quat

        q = np.stack([self._signals[k] for k in _QUAT], axis=-1)
        m = np.logical_and.reduce([self._mask[k] for k in _QUAT])
        q[~m] = (1.0, 0.0, 0.0, 0.0)  # placeholder at invalid samples; masked out below
        # Host-side data in float64 whatever the caller's JAX default: a scoped x64 context,
        # not a global configuration change.
        with jax.enable_x64(True):
            ypr = np.array(jax.vmap(euler_from_quat)(jax.numpy.asarray(q)), dtype=np.float64)
        ypr[~m] = 0.0
        return EulerAngles(ypr[:, 2], ypr[:, 1], ypr[:, 0], m)

    def __repr__(self) -> str:
        masked = {k: int((~m).sum()) for k, m in self._mask.items() if not m.all()}
        parts = [
            f"{len(self)} samples",
            f"t = {self._time[0]:.6g}..{self._time[-1]:.6g} s",
            f"{self.sample_rate:.6g} Hz",
            f"inputs={self.inputs}",
            f"measurements={self.measurements}",
        ]
        if masked:
            parts.append("masked=" + ", ".join(f"{k}: {n}" for k, n in masked.items()))
        name = f"{self.name!r}, " if self.name else ""
        return f"FlightLog({name}{', '.join(parts)})"

    # --- new logs from this one -----------------------------------------------------------

    def _with_nan(self) -> dict[str, np.ndarray]:
        """Signals with NaN at masked samples (to rebuild a log with the same masks)."""
        return {k: np.where(self._mask[k], v, np.nan) for k, v in self._signals.items()}

    def _take(self, index: Any, name: str | None = None) -> FlightLog:
        signals = {k: v[index] for k, v in self._with_nan().items()}
        return FlightLog(
            self._time[index],
            signals,
            name=self.name if name is None else name,
            metadata=self.metadata,
            nan_policy="mask",
        )

    def slice(self, t0: float, t1: float) -> FlightLog:
        """The samples with ``t0 ≤ time ≤ t1`` (s), as a new `FlightLog` (at least two)."""
        index = np.flatnonzero((self._time >= t0) & (self._time <= t1))
        if index.size < 2:
            raise ValueError(
                f"slice({t0!r}, {t1!r}) holds {index.size} sample(s) of a log that covers "
                f"t = {_span(self._time)} s; a FlightLog needs at least two."
            )
        return self._take(slice(index[0], index[-1] + 1))

    def resample(
        self,
        rate: float | None = None,
        times: Any = None,
        *,
        max_gap: float | None = None,
    ) -> FlightLog:
        """The log at new sample times, by linear interpolation that never bridges a gap.

        Give either `rate` (Hz: times ``t_0 + k / rate`` up to the last sample) or `times`
        (s, strictly increasing, inside ``[time[0], time[-1]]``; outside is an error).

        A new sample at time ``t`` with ``time[i] ≤ t ≤ time[i+1]`` interpolates linearly
        between the original samples ``i`` and ``i+1``, and is valid only if both are
        (a sample exactly at an original time takes that sample and its mask). So a masked
        sample masks every new sample within one interval of it: NaN gaps are never
        interpolated across. With `max_gap` (s), new samples in an original interval
        longer than that (missing rows) are masked too. ``roll`` and ``yaw`` interpolate
        along the shorter arc and are wrapped to (−π, π]; a complete quaternion
        ``quat_*`` is interpolated component-wise on the same hemisphere and normalised
        (nlerp; samples at original times are kept as they are).

        **Returns:** a new `FlightLog` with the same signals and metadata.
        """
        t = self._time
        if (rate is None) == (times is None):
            raise ValueError("resample needs exactly one of rate (Hz) or times (s).")
        if rate is not None:
            if not (rate > 0 and math.isfinite(rate)):
                raise ValueError(f"rate must be a positive number of Hz, got {rate!r}.")
            n = int(math.floor((t[-1] - t[0]) * rate * (1 + 1e-12))) + 1
            new = t[0] + np.arange(n) / rate
            new = new[new <= t[-1]]
        else:
            new = np.array(times, dtype=np.float64).reshape(-1)
            outside = (new < t[0]) | (new > t[-1]) | ~np.isfinite(new)
            if outside.any():
                i = int(np.flatnonzero(outside)[0])
                raise ValueError(
                    f"times[{i}] = {float(new[i])!r} s is outside the log (t = {_span(t)} s);"
                    " resample does not extrapolate, slice the requested times to that range."
                )
        if new.size < 2 or np.any(np.diff(new) <= 0):
            raise ValueError("resample needs at least two strictly increasing new times.")
        # Bracketing interval [i, i+1] of each new time; exact hits take sample i alone.
        i = np.clip(np.searchsorted(t, new, side="right") - 1, 0, t.size - 2)
        frac = (new - t[i]) / (t[i + 1] - t[i])
        exact_left = new == t[i]
        exact_right = new == t[i + 1]
        frac = np.where(exact_left, 0.0, np.where(exact_right, 1.0, frac))
        bridged = np.ones(new.shape, dtype=bool)
        if max_gap is not None:
            bridged = (t[i + 1] - t[i] <= max_gap) | exact_left | exact_right

        def valid_of(m: np.ndarray) -> np.ndarray:
            both = m[i] & m[i + 1] & bridged
            return np.where(exact_left, m[i], np.where(exact_right, m[i + 1], both))

        def lerp(x: np.ndarray, wrap: bool = False) -> np.ndarray:
            x0, x1 = x[i], x[i + 1]
            d = x1 - x0
            if wrap:
                d = np.mod(d + np.pi, 2 * np.pi) - np.pi
            y = np.where(exact_left, x0, np.where(exact_right, x1, x0 + frac * d))
            if wrap:
                y = np.where(y > np.pi, y - 2 * np.pi, np.where(y <= -np.pi, y + 2 * np.pi, y))
            return y

        out: dict[str, np.ndarray] = {}
        for k, x in self._signals.items():
            out[k] = np.where(valid_of(self._mask[k]), lerp(x, k in _WRAPPED), np.nan)
        if all(k in self._signals for k in _QUAT):
            q = np.stack([self._signals[k] for k in _QUAT], axis=-1)
            m = valid_of(np.logical_and.reduce([self._mask[k] for k in _QUAT]))
            q0, q1 = q[i], q[i + 1]
            q1 = np.where(np.sum(q0 * q1, axis=-1, keepdims=True) < 0, -q1, q1)
            qi = q0 + frac[:, None] * (q1 - q0)
            norm = np.linalg.norm(qi, axis=-1, keepdims=True)
            qi = np.where(norm > 0, qi / np.where(norm > 0, norm, 1.0), np.nan)
            # An exact hit takes the original sample as it is (not renormalised).
            qi = np.where(exact_left[:, None], q[i], np.where(exact_right[:, None], q[i + 1], qi))
            for j, k in enumerate(_QUAT):
                out[k] = np.where(m, qi[:, j], np.nan)
        return FlightLog(new, out, name=self.name, metadata=self.metadata, nan_policy="mask")

    def split(self, boundaries: Iterable[float]) -> list[FlightLog]:
        """Cut the log at the given times (s) into consecutive pieces.

        Boundaries ``b_1 < … < b_k`` strictly inside the log give ``k + 1`` pieces
        ``[t_0, b_1), [b_1, b_2), …, [b_k, t_end]``: each sample goes to exactly one piece,
        and each piece must hold at least two samples.
        """
        b = np.array(list(boundaries), dtype=np.float64)
        t = self._time
        if b.size and (np.any(np.diff(b) <= 0) or b[0] <= t[0] or b[-1] >= t[-1]):
            raise ValueError(
                f"split boundaries must increase strictly and lie inside the log "
                f"(t = {_span(t)} s), got {b.tolist()}."
            )
        edges = np.concatenate([[0], np.searchsorted(t, b, side="left"), [t.size]])
        pieces = []
        for j, (a, z) in enumerate(zip(edges[:-1], edges[1:], strict=True)):
            if z - a < 2:
                raise ValueError(
                    f"split piece {j} (from t = {float(t[min(a, t.size - 1)])!r} s) holds {z - a} "
                    "sample(s); every piece needs at least two: move or drop that boundary."
                )
            pieces.append(self._take(slice(a, z), name=f"{self.name}[{j}]"))
        return pieces

    def maneuvers(
        self,
        threshold: float | Mapping[str, float] | None = None,
        *,
        inputs: Sequence[str] | None = None,
        margin: float = 1.0,
        merge_gap: float = 1.0,
        min_duration: float = 0.0,
    ) -> list[FlightLog]:
        """Find the manoeuvres in the log from its inputs, and return each as a `FlightLog`.

        The rule, for each input ``u`` among `inputs` (default: all inputs present):

        1. its trim value is the median of its valid samples (so the log must be mostly
           quiet, more than half of it at trim);
        2. a sample is *active* where ``|u − median| > threshold`` for any of the inputs
           (default threshold: 1° = 0.01745 rad for surfaces, 0.05 for throttle; a float
           applies to all, a dict per input);
        3. active runs closer than `merge_gap` s are merged (a doublet's zero crossing is
           one manoeuvre), runs whose active span is shorter than `min_duration` s dropped;
        4. each is widened by `margin` s before and after (clipped to the log) to include
           the trimmed lead-in and the free response; pieces that then overlap are merged.

        **Returns:** the manoeuvres in time order (empty if the inputs never leave trim).
        """
        names = tuple(inputs) if inputs is not None else self.inputs
        for k in names:
            if k not in INPUTS:
                raise ValueError(f"maneuvers uses inputs ({', '.join(INPUTS)}); got {k!r}.")
            if k not in self._signals:
                raise ValueError(
                    f"Input {k!r} is not in this log; it has inputs {self.inputs or 'none'}."
                )
        if not names:
            raise ValueError("maneuvers needs at least one input signal in the log.")
        t = self._time
        active = np.zeros(t.shape, dtype=bool)
        for k in names:
            m = self._mask[k]
            if not m.any():
                continue
            if isinstance(threshold, Mapping):
                thr = float(threshold[k])
            elif threshold is not None:
                thr = float(threshold)
            else:
                thr = 0.05 if k == "throttle" else math.radians(1.0)
            x = self._signals[k]
            active |= m & (np.abs(x - np.median(x[m])) > thr)
        spans = [(t[a], t[z - 1]) for a, z in _runs(active)]
        merged: list[list[float]] = []
        for s0, s1 in spans:
            if merged and s0 - merged[-1][1] < merge_gap:
                merged[-1][1] = s1
            else:
                merged.append([s0, s1])
        merged = [s for s in merged if s[1] - s[0] >= min_duration]
        widened: list[list[float]] = []
        for s0, s1 in merged:
            a, z = max(s0 - margin, t[0]), min(s1 + margin, t[-1])
            if widened and a <= widened[-1][1]:
                widened[-1][1] = z
            else:
                widened.append([a, z])
        out = []
        for j, (a, z) in enumerate(widened):
            index = np.flatnonzero((t >= a) & (t <= z))
            if index.size >= 2:
                out.append(self._take(slice(index[0], index[-1] + 1), f"{self.name}[m{j}]"))
        return out

    def to_dataframe(self):
        """A `pandas.DataFrame` with a ``time`` column (s) and one column per signal (SI).

        Masked samples are NaN, so ``FlightLog.from_dataframe(log.to_dataframe())`` (or a
        CSV/Parquet round trip) gives back the same log.
        """
        import pandas as pd

        return pd.DataFrame({"time": self._time, **self._with_nan()})


def read_ulog(path: Any, **kwargs: Any) -> FlightLog:
    """Read a PX4 ULog file into a `FlightLog`: the same as `FlightLog.from_ulog` (see there)."""
    return FlightLog.from_ulog(path, **kwargs)


def read_dataflash(path: Any, **kwargs: Any) -> FlightLog:
    """Read an ArduPilot DataFlash ``.bin`` log into a `FlightLog`: the same as
    `FlightLog.from_dataflash` (see there)."""
    return FlightLog.from_dataflash(path, **kwargs)
