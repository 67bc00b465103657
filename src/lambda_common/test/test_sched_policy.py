"""SCHED_BATCH for lock-step node processes: set when asked, before the DDS threads exist; never by default."""

import os
import subprocess
import sys

import pytest

from lambda_common.runtime import SCHED_ENV, apply_sched_policy

_PROBE = (
    "import os, threading\n"
    "from lambda_common.runtime import apply_sched_policy\n"
    "r = apply_sched_policy()\n"
    "seen = []\n"
    "t = threading.Thread(target=lambda: seen.append(os.sched_getscheduler(0))); t.start(); t.join()\n"
    "print(r, os.sched_getscheduler(0) == os.SCHED_BATCH, seen[0] == os.SCHED_BATCH)\n"
)


def _probe(value):
    env = {k: v for k, v in os.environ.items() if k != SCHED_ENV}
    if value is not None:
        env[SCHED_ENV] = value
    out = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    return out.stdout.split()


@pytest.mark.skipif(not hasattr(os, "SCHED_BATCH"), reason="no SCHED_BATCH on this OS")
def test_batch_policy_is_set_when_asked_and_inherited_by_later_threads():
    assert _probe("batch") == ["batch", "True", "True"]


def test_default_policy_without_the_variable_or_with_another_value():
    assert _probe(None)[0] == "None"
    assert _probe("fifo")[0] == "None"  # only "batch" is understood: nothing real-time from a variable


def test_a_refused_policy_is_reported_not_raised(monkeypatch):
    def refuse(*_a):
        raise PermissionError("not permitted")

    monkeypatch.setenv(SCHED_ENV, "batch")
    monkeypatch.setattr(os, "sched_setscheduler", refuse, raising=False)
    monkeypatch.setattr(os, "SCHED_BATCH", 3, raising=False)
    monkeypatch.setattr(os, "sched_param", lambda p: p, raising=False)
    assert apply_sched_policy().startswith("SCHED_BATCH refused")
