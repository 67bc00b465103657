"""Every declared executable resolves the way ``ros2 run`` resolves it, and nodes stop cleanly.

Node executables are the console scripts whose entry point is ``<pkg>.<something>_node:main``;
they must start, log a line, and exit 0 without a traceback within 5 s of SIGINT or SIGTERM.
"""

import importlib.metadata
import os
import pathlib
import signal
import subprocess
import threading
import time

import pytest
from ament_index_python.packages import get_package_prefix, get_packages_with_prefixes

ROOT = pathlib.Path(__file__).resolve().parents[1]
PACKAGES = sorted(p.parent.name for p in (ROOT / "src").glob("*/package.xml"))


def _console_scripts(pkg):
    dist = importlib.metadata.distribution(pkg)
    return sorted((ep.name, ep.value) for ep in dist.entry_points if ep.group == "console_scripts")


EXECUTABLES = [(pkg, name, value) for pkg in PACKAGES for name, value in _console_scripts(pkg)]
NODES = [(pkg, name) for pkg, name, value in EXECUTABLES if value.endswith("_node:main")]


def test_every_package_is_in_the_ament_index_of_the_install():
    install = (ROOT / "install").resolve()
    index = get_packages_with_prefixes()
    for pkg in PACKAGES:
        assert pkg in index, f"{pkg} has no ament index marker on AMENT_PREFIX_PATH"
        assert pathlib.Path(index[pkg]).resolve() == install
    assert "std_msgs" in index  # the venv prefix holds the message packages


@pytest.mark.parametrize("pkg,exe,_value", EXECUTABLES, ids=[f"{p}/{e}" for p, e, _ in EXECUTABLES])
def test_executable_resolves_like_ros2_run(pkg, exe, _value):
    path = pathlib.Path(get_package_prefix(pkg)) / "lib" / pkg / exe
    assert path.is_file() and os.access(path, os.X_OK), path
    assert path.resolve().is_relative_to((ROOT / "install").resolve())


def test_every_node_package_declares_a_node():
    with_nodes = {pkg for pkg, _ in NODES}
    for pkg in PACKAGES:
        if pkg not in ("lambda_common", "lambda_model"):  # libraries without nodes
            assert pkg in with_nodes, f"{pkg} declares no node executable"


def _start(pkg, exe, *args):
    path = pathlib.Path(get_package_prefix(pkg)) / "lib" / pkg / exe
    proc = subprocess.Popen(
        [str(path), *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1", "RCUTILS_LOGGING_BUFFERED_STREAM": "0"},
    )
    lines: list[str] = []
    started = threading.Event()

    def pump(stream):
        for line in stream:
            lines.append(line)
            started.set()

    threads = [threading.Thread(target=pump, args=(s,), daemon=True) for s in (proc.stdout, proc.stderr)]
    for t in threads:
        t.start()
    return proc, lines, started, threads


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("pkg,exe", NODES, ids=[f"{p}/{e}" for p, e in NODES])
def test_node_starts_and_stops_cleanly(pkg, exe, sig):
    proc, lines, started, threads = _start(pkg, exe)
    try:
        assert started.wait(30.0), f"{exe} logged nothing within 30 s"
        time.sleep(0.5)
        assert proc.poll() is None, f"{exe} exited early: {''.join(lines)}"
        t0 = time.monotonic()
        proc.send_signal(sig)
        rc = proc.wait(timeout=5.0)
        assert time.monotonic() - t0 < 5.0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    for t in threads:
        t.join(timeout=2.0)
    out = "".join(lines)
    assert rc == 0, out
    assert "Traceback" not in out, out


def test_ros_args_and_params_file_reach_the_node(ros, tmp_path):
    """``--ros-args -p`` and ``--params-file`` set parameters of a started node."""
    from rcl_interfaces.srv import GetParameters

    params = tmp_path / "params.yaml"
    params.write_text("/**:\n  ros__parameters:\n    rate:\n      2.5\n")
    proc, lines, started, _ = _start(
        "lambda_experiments",
        "replay",
        "--ros-args",
        "--params-file",
        str(params),
        "-r",
        "__node:=replay_under_test",
        "-p",
        "bags:=['a.bag']",
    )
    try:
        client_node = ros.node("param_probe")
        cli = client_node.create_client(GetParameters, "/replay_under_test/get_parameters")
        assert cli.wait_for_service(timeout_sec=30.0), "".join(lines)
        fut = cli.call_async(GetParameters.Request(names=["rate", "bags"]))
        assert ros.wait_for(fut.done, 10.0)
        rate, bags = fut.result().values
        assert rate.double_value == 2.5
        assert list(bags.string_array_value) == ["a.bag"]
    finally:
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=5.0) == 0
