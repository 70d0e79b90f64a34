"""``OUT.lock``: one sweep at a time writes a result file."""

import contextlib
import os
import socket
import time
from pathlib import Path


def _lock_holder(lock: Path) -> tuple[int, str] | None:
    """``(pid, host)`` written in ``lock``; ``None`` if it cannot be read or parsed."""
    try:
        pid, host = lock.read_text().split()[:2]
        return int(pid), host
    except (OSError, ValueError):
        return None


def _running(pid: int, host: str) -> bool:
    """Whether the process ``pid`` on ``host`` may still run (another host's: assume so)."""
    if host != socket.gethostname():
        return True
    if pid == os.getpid():
        return False  # this process's own lock, left by a sweep that is over
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # e.g. PermissionError: it runs, as another user
        return True
    return True


class Lock:
    """``OUT.lock``: created with ``O_CREAT | O_EXCL`` holding ``"pid host"``.

    ``acquire`` refuses (``FileExistsError``, one line) while another live process holds
    it; a lock whose process is gone is taken over, with a note in ``notes``.
    ``release`` removes it if this process holds it.
    """

    def __init__(self, path: Path):
        self.path = path
        self.held = False
        self.notes: list[str] = []

    def acquire(self):
        me = f"{os.getpid()} {socket.gethostname()}\n"
        for _ in range(5):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                self._take_over_if_stale()
                continue
            with os.fdopen(fd, "w") as f:
                f.write(me)
            self.held = True
            return
        raise FileExistsError(f"sweep: could not take the lock {self.path}; try again.")

    def _take_over_if_stale(self):
        holder = _lock_holder(self.path)
        if holder is None:
            try:
                age = time.time() - self.path.stat().st_mtime
            except FileNotFoundError:
                return  # released meanwhile: try again
            if age < 10.0:  # being written by a sweep starting this instant
                time.sleep(0.2)
                return
            stale = "which is unreadable"
        else:
            pid, host = holder
            if _running(pid, host):
                out = self.path.with_name(self.path.name.removesuffix(".lock"))
                raise FileExistsError(
                    f"sweep: another sweep (pid {pid} on {host}) is writing {out}; wait for it "
                    f"to finish, or choose another out= (--out); if no sweep is running, delete "
                    f"{self.path}."
                )
            stale = f"of pid {pid}, which is no longer running"
        # Take it over: rename it away (atomic), then check it is still the stale one.
        aside = self.path.with_name(f"{self.path.name}.{os.getpid()}.stale")
        try:
            os.replace(self.path, aside)
        except FileNotFoundError:
            return
        if _lock_holder(aside) != holder:  # another sweep took it over meanwhile: put it back
            with contextlib.suppress(OSError):
                os.link(aside, self.path)
        with contextlib.suppress(OSError):
            os.remove(aside)
        if holder is None or holder[0] != os.getpid():
            self.notes.append(f"sweep: took over the stale lock {self.path} ({stale})")

    def release(self):
        if not self.held:
            return
        self.held = False
        if _lock_holder(self.path) == (os.getpid(), socket.gethostname()):
            with contextlib.suppress(OSError):
                os.remove(self.path)
