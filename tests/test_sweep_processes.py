"""Sweeps across devices and processes, and a sweep killed mid-run: same file as one process.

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


@pytest.mark.slow
def test_two_processes_equal_one(tmp_path, reference):
    """`jax.distributed` on localhost, 2 processes × 2 devices; process 0 writes the file."""
    out = tmp_path / "two.nc"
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
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=env,
        )  # fmt: skip
        for i in range(2)
    ]
    outputs = [p.communicate(timeout=300) for p in procs]
    for p, (o, e) in zip(procs, outputs, strict=True):
        assert p.returncode == 0, f"{o}\n{e[-4000:]}"
    assert "devices 4 processes 2" in outputs[0][0]
    _same(out, reference)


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
