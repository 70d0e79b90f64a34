"""Starting the processes of a multi-process sweep (``jax.distributed``) so that it cannot time out.

XLA:CPU's cross-process collectives (Gloo) connect lazily: the first collective over a
set of devices makes every process publish its address in the coordinator's key-value
store and wait for the others' with a fixed 30 s deadline, which no option changes. A
sweep's first collective over all devices gathers its first chunk, right after each
process has compiled the flight program on its own; on a loaded machine one process
can finish compiling more than 30 s after the other, and the sweep dies with ``Gloo
context initialization failed: DEADLINE_EXCEEDED: GetKeyValue() timed out``. ``start``
makes those connections at start-up instead, right after a barrier whose timeout is
``timeout``, while the processes are in step. Later collectives reuse them (XLA keeps one
per set of devices) and wait for a late process as long as XLA's collective timeout
(30 min).

``jax.distributed.initialize`` aborts the process, with a C++ stack trace, when the
processes do not all register within its timeout. So before it, the processes meet on
the coordinator's port with plain sockets (``_rendezvous``): process 0 listens there,
every other process connects (retrying until ``timeout``) and says how many processes it
expects and which it is; process 0 answers once all have come, and releases the port to
JAX's coordinator. A busy port, a missing process, a different ``--num-processes`` or a
repeated ``--process-id`` is then a ``DistributedStartError``: one line naming the
coordinator and what to check.
"""

import itertools
import socket
import time

import jax
import numpy as np
from jax._src import distributed as _jax_distributed  # the client's barrier (not public)

from ._flight import broadcast, sample_sharding, to_host

DEFAULT_TIMEOUT = 300  # s: jax.distributed.initialize's own default
_calls = itertools.count()
_CHECK = (
    "check that every process got the same --coordinator and --num-processes and a "
    "distinct --process-id, that process 0 is running, and that no firewall blocks the port"
)


class DistributedStartError(RuntimeError):
    """The processes of a sweep could not be started together (one line: what to check)."""


def check_arguments(coordinator, num_processes, process_id) -> bool:
    """Whether the arguments ask for several processes; ``ValueError`` if they do not fit."""
    given = [coordinator, num_processes, process_id]
    if all(v is None for v in given):
        return False
    if any(v is None for v in given):
        raise ValueError(
            "--coordinator, --num-processes and --process-id go together (the arguments of "
            "jax.distributed.initialize)"
        )
    if num_processes < 1 or not 0 <= process_id < num_processes:
        raise ValueError(f"--process-id must be in 0..{num_processes - 1} and --num-processes ≥ 1")
    _host_port(coordinator)
    return True


def _host_port(coordinator: str) -> tuple[str, int]:
    host, sep, port = str(coordinator).rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(
            f"--coordinator must be HOST:PORT (e.g. 127.0.0.1:12345), not {coordinator!r}"
        )
    return host.strip("[]"), int(port)


def start(
    coordinator: str, num_processes: int, process_id: int, *, timeout: float = DEFAULT_TIMEOUT
):
    """``jax.distributed.initialize``, a barrier, and every collective's connection made.

    **Arguments:** those of ``jax.distributed.initialize``; ``timeout``: seconds to wait
    for the coordinator and for all processes to arrive (at each step).

    **Raises:** ``DistributedStartError`` (one line) when the processes do not come
    together within ``timeout``; ``ValueError`` for malformed arguments.
    """
    check_arguments(coordinator, num_processes, process_id)
    if not timeout > 0:
        raise ValueError(f"the distributed timeout must be > 0 s, not {timeout}")
    where = f"coordinator {coordinator} (process {process_id} of {num_processes})"
    host, port = _host_port(coordinator)
    _rendezvous(host, port, num_processes, process_id, timeout, where)
    try:
        jax.distributed.initialize(
            coordinator_address=coordinator,
            num_processes=num_processes,
            process_id=process_id,
            initialization_timeout=max(1, int(round(timeout))),
        )
    except Exception as e:  # a JaxRuntimeError, or a RuntimeError from a second call
        raise DistributedStartError(
            f"jax.distributed did not start with {where}: {_first_line(e)}; {_CHECK}"
        ) from None
    connect_collectives(timeout=timeout, where=where)


def connect_collectives(devices=None, *, timeout: float = DEFAULT_TIMEOUT, where: str = ""):
    """Make the cross-process connections a sweep over ``devices`` uses, all processes in step.

    A barrier (``timeout`` seconds) first, so that no process is more than moments ahead
    of another; then one broadcast from process 0 (the sweep's collective over the
    processes) and one gather of a sample-sharded array over ``devices`` (default: all
    devices; the sweep's collective over the devices). Every process must call it.
    """
    if jax.process_count() == 1:
        return
    devices = list(jax.devices() if devices is None else devices)
    where = where or f"coordinator {_jax_distributed.global_state.coordinator_address}"
    try:
        _barrier(f"jaxaero_sweep_start_{next(_calls)}", timeout)  # a new name each call
        broadcast(np.zeros(1, np.int32))
        x = np.arange(len(devices), dtype=np.int32)
        to_host(jax.make_array_from_callback(x.shape, sample_sharding(devices), lambda i: x[i]))
    except Exception as e:
        raise DistributedStartError(
            f"the processes did not all arrive within {timeout:g} s ({where}): "
            f"{_first_line(e)}; {_CHECK}"
        ) from None


def _barrier(name: str, timeout: float):
    client = _jax_distributed.global_state.client
    if client is not None:
        client.wait_at_barrier(name, int(timeout * 1000))


_HELLO = "jaxaero-sweep"


def _rendezvous(host: str, port: int, num_processes: int, process_id: int, timeout, where):
    """All processes meet on the coordinator's port before JAX does (see the module's text)."""
    if num_processes == 1:
        return
    deadline = time.monotonic() + timeout
    if process_id == 0:
        _serve(port, num_processes, deadline, timeout, where)
    else:
        _join(host, port, num_processes, process_id, deadline, timeout, where)


def _serve(port: int, num_processes: int, deadline: float, timeout, where):
    """Process 0: wait for processes 1..P-1, check what they expect, answer them all."""
    try:
        server = socket.create_server(("", port), family=socket.AF_INET6, dualstack_ipv6=True)
    except (OSError, ValueError):
        try:
            server = socket.create_server(("", port))
        except OSError as e:
            raise DistributedStartError(
                f"process 0 cannot serve {where}: port {port} is in use ({e.strerror}); "
                "choose a free port for --coordinator on every process"
            ) from None
    joined, problem = {}, None
    with server:
        while len(joined) < num_processes - 1 and problem is None:
            left = deadline - time.monotonic()
            if left <= 0:
                break
            server.settimeout(left)
            try:
                conn, _ = server.accept()
            except TimeoutError:
                break
            conn.settimeout(max(1.0, min(10.0, left)))
            try:
                words = conn.makefile("r").readline().split()
            except OSError:
                conn.close()
                continue
            if len(words) != 3 or words[0] != _HELLO or not all(w.isdigit() for w in words[1:]):
                conn.close()  # not one of ours (a port scanner, a stale client): ignore it
                continue
            expected, pid = int(words[1]), int(words[2])
            if expected != num_processes:
                problem = (
                    f"process {pid} was started with --num-processes {expected}, "
                    f"process 0 with {num_processes}"
                )
            elif pid in joined or not 0 < pid < num_processes:
                problem = f"two processes were started with --process-id {pid}"
            if problem is None:
                joined[pid] = conn
            else:
                joined[-1] = conn  # told below, with the others
        if problem is None and len(joined) < num_processes - 1:
            missing = [i for i in range(1, num_processes) if i not in joined]
            problem = (
                f"process(es) {', '.join(map(str, missing))} did not come within {timeout:g} s"
            )
        for conn in joined.values():
            with conn:
                try:
                    conn.sendall(b"ok\n" if problem is None else f"error {problem}\n".encode())
                except OSError:
                    pass
    if problem is not None:
        raise DistributedStartError(f"{where}: {problem}; {_CHECK}")


def _join(host, port, num_processes, process_id, deadline: float, timeout, where):
    """Process i > 0: reach process 0 (retrying until the deadline), say who, wait for it."""
    reason = "no answer"
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            raise DistributedStartError(
                f"no answer from {where} within {timeout:g} s ({reason}); {_CHECK}"
            )
        try:
            conn = socket.create_connection((host, port), timeout=min(2.0, left))
        except OSError as e:
            reason = e.strerror or str(e)
            time.sleep(min(0.25, max(0.0, deadline - time.monotonic())))
            continue
        with conn:
            conn.settimeout(max(0.1, deadline - time.monotonic()))
            try:
                conn.sendall(f"{_HELLO} {num_processes} {process_id}\n".encode())
                reply = conn.makefile("r").readline().strip()
            except TimeoutError:
                raise DistributedStartError(
                    f"the processes did not all come within {timeout:g} s ({where}); {_CHECK}"
                ) from None
            except OSError as e:
                reply, reason = "", e.strerror or str(e)
        if reply == "ok":
            return
        if reply.startswith("error "):
            raise DistributedStartError(f"{where}: {reply[6:]}; {_CHECK}")
        # Closed without an answer: process 0 of an earlier run, or not a jaxaero sweep.
        reason = f"something on port {port} that is not process 0 of this sweep"
        time.sleep(min(0.5, max(0.0, deadline - time.monotonic())))


def _first_line(e: BaseException) -> str:
    text = str(e).strip().splitlines()
    return (text[0] if text else type(e).__name__)[:300]
