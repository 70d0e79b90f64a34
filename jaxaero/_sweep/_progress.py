"""What a sweep tells its user: compilation, progress, idle CPU cores, what an interrupt kept.

Progress goes to stderr: a tqdm bar when stderr is a terminal, otherwise plain lines (a
log file or a CI job gets ``sweep: 400/1000 flights (40 %) in 12 s, ETA 18 s``). Both
start once the chunk program is compiled, so compilation is never counted in a rate or
an ETA; one line before it says that the sweep is compiling.
"""

import math
import os
import sys
import time
import warnings
from pathlib import Path
from typing import TextIO

import jax

LINE_INTERVAL_S = 10.0
"""Without a terminal: a progress line after a chunk once this long has passed since the last."""
LINE_FRACTION = 0.1
"""… or once another tenth of the flights is done (and always after the last chunk)."""

_XLA_DEVICES_FLAG = "--xla_force_host_platform_device_count"
_cores_hint_given = False


def duration(seconds: float) -> str:
    """``"12 s"``, ``"3 min 05 s"``, ``"2 h 07 min"``."""
    s = max(0, round(seconds))
    if s < 60:
        return f"{seconds:.1f} s" if seconds < 10 else f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {s % 3600 // 60:02d} min"


class Progress:
    """A sweep's progress on ``stream`` (default: stderr, looked up when created).

    ``compiling`` prints one line before the sweep traces its flight, ``started`` one when
    the first chunk's call returns (JAX compiles in that call and runs the chunk
    asynchronously) and starts the clock: the bar (on a terminal) or the plain lines
    (otherwise) measure rate and ETA from there, over the flights of this run only (not
    those an earlier, resumed run saved). ``update(k)`` after each finished chunk;
    ``close()`` at the end. With ``show=False`` every method does nothing.
    """

    def __init__(
        self,
        total: int,
        *,
        show: bool = True,
        stream: TextIO | None = None,
        clock=time.monotonic,
    ):
        self.total = total
        self.done = 0
        self.show = show
        self.stream = sys.stderr if stream is None else stream
        self.clock = clock
        isatty = getattr(self.stream, "isatty", None)
        self.terminal = bool(isatty and isatty())
        self._initial = 0
        self._bar = None
        self._start = None
        self._compile_start = None
        self._last_time = None
        self._last_tenth = None

    def _print(self, line: str):
        print(line, file=self.stream, flush=True)

    def compiling(self, num_devices: int):
        """Say that the flight program (for ``num_devices`` devices) is traced and compiled."""
        if not self.show:
            return
        self._compile_start = self.clock()
        self._print(
            f"sweep: compiling the flight program for {num_devices} device(s) (progress starts "
            "after it) ..."
        )

    def started(self, saved: int = 0):
        """The first chunk is dispatched (``saved`` flights were on disk already): say how
        long compiling took; start the clock."""
        self.done = self._initial = saved
        if not self.show:
            return
        now = self.clock()
        todo = self.total - self.done
        earlier = f" ({self.done} saved earlier)" if self.done else ""
        took = 0.0 if self._compile_start is None else now - self._compile_start
        # Tracing a flight alone takes seconds: a faster start reused this process's program.
        ready = f"compiled in {duration(took)}" if took >= 1 else "compiled earlier in this process"
        self._print(f"sweep: {ready}; flying {todo} of {self.total} flights{earlier}")
        self._start = self._last_time = now
        self._last_tenth = self._tenth(self.done)
        if self.terminal:
            from tqdm.std import tqdm

            self._bar = tqdm(
                total=self.total,
                initial=self.done,
                unit="flight",
                desc="sweep",
                dynamic_ncols=True,
                file=self.stream,
            )

    def _tenth(self, done: int) -> int:
        return math.floor(done / self.total / LINE_FRACTION + 1e-9)

    def update(self, k: int):
        """``k`` more flights are finished (and saved, when the sweep writes a file)."""
        self.done += k
        if not self.show or self._start is None:
            return
        if self._bar is not None:
            self._bar.update(k)
            return
        now = self.clock()
        tenth = self._tenth(self.done)
        if (
            self.done < self.total
            and tenth <= self._last_tenth
            and now - self._last_time < LINE_INTERVAL_S
        ):
            return
        self._last_time, self._last_tenth = now, tenth
        self._print(self.line(now))

    def line(self, now: float) -> str:
        """The plain progress line at time ``now`` (of ``clock``)."""
        elapsed = now - self._start
        percent = math.floor(100 * self.done / self.total)
        text = f"sweep: {self.done}/{self.total} flights ({percent} %) in {duration(elapsed)}"
        flown = self.done - self._initial
        if self.done < self.total and flown > 0 and elapsed > 0:
            text += f", ETA {duration((self.total - self.done) * elapsed / flown)}"
        return text

    def close(self):
        if self._bar is not None:
            self._bar.close()
            self._bar = None


def hint_cores(stacklevel: int = 3) -> None:
    """Warn (once per process) when JAX has one CPU device on a machine with more cores.

    ``sweep`` shards each chunk over the devices; XLA:CPU gives one device unless told
    otherwise before JAX starts, which a library must not do for its user. No warning
    when ``XLA_FLAGS`` already sets the device count, with several processes, or on
    other platforms.
    """
    global _cores_hint_given
    if _cores_hint_given or jax.process_count() > 1:
        return
    cores = os.cpu_count() or 1
    devices = jax.devices()
    if cores < 2 or len(devices) != 1 or devices[0].platform != "cpu":
        return
    if _XLA_DEVICES_FLAG.lstrip("-") in os.environ.get("XLA_FLAGS", ""):
        return
    _cores_hint_given = True
    warnings.warn(
        f"sweep: flying on 1 CPU device of this {cores}-core machine; to use every core, set "
        f"XLA_FLAGS={_XLA_DEVICES_FLAG}={cores} in the environment before JAX is imported "
        "(the jaxaero command line does), or pass devices= to silence this.",
        UserWarning,
        stacklevel=stacklevel,
    )


class SweepInterrupted(KeyboardInterrupt):
    """A sweep stopped by Ctrl-C (it is a ``KeyboardInterrupt``), and what it kept.

    ``saved`` of the ``total`` flights are in the chunk folder ``partial`` (``None`` when
    the sweep kept its results in memory: then nothing is saved). ``out_exists``: the
    result path already holds a file (an ``overwrite`` run keeps the earlier result
    until it replaces it), which a resumed sweep would find instead of the chunk folder.
    """

    def __init__(self, saved: int, total: int, partial: Path | None, out_exists: bool = False):
        self.saved = saved
        self.total = total
        self.partial = partial
        self.out_exists = out_exists
        super().__init__(f"sweep: {self.describe()}")

    def __reduce__(self):
        return type(self), (self.saved, self.total, self.partial, self.out_exists)

    def describe(self, resume: str = "resume=True", overwrite: str = "overwrite=True") -> str:
        """What was kept and how to finish, naming the options ``resume`` and ``overwrite``."""
        if self.partial is None:
            return (
                f"interrupted; the {self.total} flights' results were kept in memory only, so "
                "none are saved; pass out= to write them as they finish and to be able to resume"
            )
        out = self.partial.with_name(self.partial.name.removesuffix(".partial"))
        if self.saved == 0:
            saved = "interrupted before any flight was saved"
        else:
            saved = f"interrupted; {self.saved} of {self.total} flights are saved in {self.partial}"
        if self.out_exists and self.saved == 0:
            return f"{saved}; {out} still holds the earlier result; rerun with {overwrite} to start"
        if self.out_exists:
            return (
                f"{saved}; {out} still holds the earlier result, which {resume} would find first: "
                f"move it away and rerun with {resume} to finish, or rerun with {overwrite} to "
                "start again"
            )
        if self.saved == 0:
            return f"{saved}; rerun with {resume} (or {overwrite}) to start again"
        return f"{saved}; rerun with {resume} to finish"
