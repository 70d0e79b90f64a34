"""Sweeps across devices and processes, and a sweep killed mid-run: same file as one process.

Also processes that start out of step (issue 17), or that cannot meet: one line each.

Each case runs ``tests/sweep_case.py`` in fresh Python processes (the device count and
``jax.distributed`` must be set before JAX starts) and compares the file it writes with
the same sweep run here on one device.
"""

import json
import os
import signal
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from sweep_case import case

import jaxaero as ja

HERE = Path(__file__).resolve().parent
SCRIPT = HERE / "sweep_case.py"


def _run(*args, check=True, timeout=300):
    env = {**os.environ, "PYTHONPATH": str(HERE)}
    proc = subprocess.run(
        [sys.executable, str(SCRIPT), *map(str, args)],
        capture_output=True,
        text=True,
        env=env,
        timeout=timeout,
    )
    if check and proc.returncode != 0:
        raise AssertionError(f"exit {proc.returncode}\n{proc.stdout}\n{proc.stderr[-4000:]}")
    return proc


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The sweep on one device of this process."""
    import jax

    model, y0, wind, kw = case()
    out = tmp_path_factory.mktemp("ref") / "ref.nc"
    ja.sweep(model, y0, wind, out=out, devices=jax.devices()[:1], **kw)
    return xr.load_dataset(out)


def _same(path, reference):
    """Same samples, parameters (bit for bit), result codes, step counts; outcomes to 1e-10.

    The parameters are drawn on the host, so they are identical. The flights are not
    bit-identical across layouts: XLA compiles a different program for a different
    per-device batch (vectorisation, fused multiply-adds), which moves the last bits,
    and an adaptive solver carries such differences along (measured ≤ 3e-12 relative).
    """
    ds = xr.load_dataset(path)
    assert ds.sizes["sample"] == reference.sizes["sample"]
    np.testing.assert_array_equal(ds["sample"].values, reference["sample"].values)
    params = json.loads(reference.attrs["parameters"])
    for name in reference.data_vars:
        a, b = ds[name].values, reference[name].values
        if name in params or not np.issubdtype(b.dtype, np.floating):
            np.testing.assert_array_equal(a, b, err_msg=name)
        else:
            np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-9, err_msg=name)
    for key in ("manifest", "fingerprint", "parameters", "outcomes"):
        assert ds.attrs[key] == reference.attrs[key]


@pytest.mark.slow
def test_four_host_devices_equal_one(tmp_path, reference):
    """Each chunk sharded over 4 CPU devices."""
    out = tmp_path / "four.nc"
    proc = _run(out, "--devices", 4)
    assert "devices 4 processes 1" in proc.stdout
    _same(out, reference)


def _free_port():
    with socket.socket() as sock:
        sock.bind(("localhost", 0))
        return sock.getsockname()[1]


def _two_processes(out, *extra, timeout=600):
    """The case as 2 `jax.distributed` processes × 2 devices on localhost: (code, out, err)."""
    env = {**os.environ, "PYTHONPATH": str(HERE)}
    port = _free_port()
    procs = [
        subprocess.Popen(
            [
                sys.executable,
                str(SCRIPT),
                str(out),
                "--devices",
                "2",
                "--coordinator",
                f"localhost:{port}",
                "--num-processes",
                "2",
                "--process-id",
                str(i),
                *map(str, extra),
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=env,
        )
        for i in range(2)
    ]
    try:
        outputs = [p.communicate(timeout=timeout) for p in procs]
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()
    return [(p.returncode, o, e) for p, (o, e) in zip(procs, outputs, strict=True)]


def _check_two(runs, out, reference):
    for code, o, e in runs:
        assert code == 0, f"{o}\n{e[-4000:]}"
    assert "devices 4 processes 2" in runs[0][1]
    _same(out, reference)


@pytest.mark.slow
def test_two_processes_equal_one(tmp_path, reference):
    """`jax.distributed` on localhost, 2 processes × 2 devices, process 0 writing the file:
    it equals the one-process sweep. Issue 17 saw 2 of 4 such runs fail on a loaded
    machine; this and the late start below are two runs per session (this test ran three
    in a row until the suite had to shrink; to repeat it, ``for i in $(seq 10); do pytest
    -p no:xdist -o addopts= -q tests/test_sweep_processes.py -k equal_one; done``)."""
    out = tmp_path / "two.nc"
    _check_two(_two_processes(out), out, reference)


@pytest.mark.slow
def test_late_process_still_joins(tmp_path, reference):
    """Process 1 starts flying 40 s after process 0, as when it compiles that much longer.

    Before issue 17 this failed every time: the first gather over all devices made
    process 0 wait for process 1's Gloo address with a fixed 30 s deadline
    (``Gloo context initialization failed: DEADLINE_EXCEEDED: GetKeyValue() timed out``).
    """
    out = tmp_path / "late.nc"
    _check_two(_two_processes(out, "--late", 40), out, reference)


_CLI_ENV = {**os.environ, "XLA_FLAGS": "--xla_force_host_platform_device_count=2"}


def _cli_command(*args):
    return [sys.executable, "-m", "jaxaero.cli", "sweep", *map(str, args)]


def _cli(*args, timeout=120):
    return subprocess.run(
        _cli_command(*args), capture_output=True, text=True, env=_CLI_ENV, timeout=timeout
    )


def test_no_coordinator_one_line(tmp_path):
    """Process 1 alone, its coordinator never up: exit 1 and one line saying what to check."""
    port = _free_port()
    proc = _cli("--n", 4, "--out", tmp_path / "r.nc", "--plots", "", "--coordinator",
                f"127.0.0.1:{port}", "--num-processes", 2, "--process-id", 1,
                "--distributed-timeout", 3)  # fmt: skip
    assert proc.returncode == 1, proc.stderr[-2000:]
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr[-2000:]
    assert lines[0].startswith("jaxaero sweep: error:")
    assert f"127.0.0.1:{port}" in lines[0]
    assert "within 3 s" in lines[0]
    assert "--num-processes" in lines[0] and "firewall" in lines[0]
    assert not (tmp_path / "r.nc").exists()


def test_coordinator_port_taken_one_line(tmp_path):
    """Process 0 on a port something listens on: exit 1 and one line naming the port."""
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        proc = _cli("--n", 4, "--out", tmp_path / "r.nc", "--plots", "", "--coordinator",
                    f"127.0.0.1:{port}", "--num-processes", 2, "--process-id", 0,
                    "--distributed-timeout", 3)  # fmt: skip
    assert proc.returncode == 1, proc.stderr[-2000:]
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr[-2000:]
    assert f"127.0.0.1:{port}" in lines[0] and f"port {port} is in use" in lines[0]


def test_different_num_processes_one_line(tmp_path):
    """Process 0 told 2 processes, process 1 told 3: both exit 1, one line saying which."""
    port = _free_port()
    common = ("--n", 4, "--out", tmp_path / "r.nc", "--plots", "", "--coordinator",
              f"127.0.0.1:{port}", "--distributed-timeout", 60)  # fmt: skip
    procs = [
        subprocess.Popen(
            _cli_command(*common, "--num-processes", count, "--process-id", i),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=_CLI_ENV,
        )
        for i, count in ((0, 2), (1, 3))
    ]
    for p in procs:
        _, err = p.communicate(timeout=180)
        assert p.returncode == 1, err[-2000:]
        lines = err.strip().splitlines()
        assert len(lines) == 1, err[-2000:]
        assert "process 1 was started with --num-processes 3, process 0 with 2" in lines[0]


@pytest.mark.slow
def test_killed_sweep_resumes_to_the_same_file(tmp_path, reference):
    """SIGKILL right after chunk 1 is written; --resume flies chunk 2 only; same file."""
    out = tmp_path / "killed.nc"
    proc = _run(out, "--kill-after", 1, check=False)
    assert proc.returncode == -signal.SIGKILL, proc.stderr[-2000:]
    partial = tmp_path / "killed.nc.partial"
    assert not out.exists()
    assert sorted(p.name for p in partial.glob("chunk_*.nc")) == [
        "chunk_000000.nc",
        "chunk_000001.nc",
    ]
    refused = _run(out, check=False)
    assert refused.returncode != 0 and "resume" in refused.stderr
    _run(out, "--resume")
    assert not partial.exists()
    _same(out, reference)
