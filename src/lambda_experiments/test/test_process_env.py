"""The environment of separate node processes: lock-step runs ask for SCHED_BATCH, free-running ones do not."""

from lambda_common.runtime import EXECUTOR_ENV, SCHED_ENV
from lambda_experiments.graph_run import process_env


def test_lockstep_process_runs_ask_for_batch_and_free_running_ones_do_not():
    base = {"PATH": "/usr/bin", SCHED_ENV: "batch"}
    assert process_env(True, 17, base={"PATH": "/usr/bin"})[SCHED_ENV] == "batch"
    assert process_env(True, 17, base={"PATH": "/usr/bin"})["ROS_DOMAIN_ID"] == "17"
    assert SCHED_ENV not in process_env(False, None, base={"PATH": "/usr/bin"})
    assert process_env(False, None, base=base)[SCHED_ENV] == "batch"  # a user's own choice passes through
    assert process_env(False, None, base={})[EXECUTOR_ENV] == "events"
