"""Recorder under the issue's load: 20,000 messages/s across 8 topics for 30 s -> written == received.

The load generator is bench/bench_recorder.py (publisher processes against the installed
recorder executable); this test runs it once and asserts on its counts, never on its timing.
"""

import os
import pathlib
import re
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_recorder_writes_everything_it_receives_at_20k_messages_per_second():
    out = subprocess.run(
        [sys.executable, str(ROOT / "bench/bench_recorder.py"), "--rate", "20000", "--duration", "30"],
        capture_output=True, text=True, timeout=240, env=dict(os.environ), check=False,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    figures = dict(re.findall(r"^([a-z -]+):\s+(-?\d+)", out.stdout, re.M))
    print(out.stdout)
    published, received = int(figures["published"]), int(figures["received"])
    written, in_bag = int(figures["written"]), int(figures["in bag"])
    assert published >= 0.9 * 20000 * 30  # the load really was applied
    assert written == received == in_bag
    assert received >= 0.99 * published  # and (almost) nothing was lost before the recorder
