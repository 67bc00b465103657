"""SIGKILL during recording: the bag is recovered with bag_recover and at most ~1 s of messages is missing.

Also: SIGINT ends the recorder executable with a finalised bag (metadata.yaml, counts = published).
"""

import os
import pathlib
import signal
import subprocess
import time

from ament_index_python.packages import get_package_prefix
from std_msgs.msg import Float64

from lambda_common import contract as c
from lambda_experiments import bag_reader as br

RATE_HZ = 400.0  # per topic; two topics
TOPICS = [c.LAMBDA_VIRTUAL, c.EXHAUST_LAMBDA]


def exe(name):
    return str(pathlib.Path(get_package_prefix("lambda_experiments")) / "lib" / "lambda_experiments" / name)


def start_recorder(bag, flush_period_s=0.5):
    topics = "[" + ",".join(t.name for t in TOPICS) + "]"
    return subprocess.Popen(
        [
            exe("recorder"),
            "--ros-args",
            "-p",
            f"output_dir:={bag}",
            "-p",
            f"topics:={topics}",
            "-p",
            f"flush_period_s:={flush_period_s}",
            "-p",
            "discovery_period_s:=0.2",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )


def publish_for(ros, pubs, duration_s, stop_at=None):
    """Publish counters on every topic at RATE_HZ; return [(wall time, i)] and what was published."""
    sent = []
    t0 = time.monotonic()
    i = 0
    while time.monotonic() - t0 < duration_s:
        now = time.monotonic()
        if stop_at is not None and now >= stop_at[0]:
            stop_at[1]()
            stop_at = None
        for p in pubs:
            p.publish(Float64(data=float(i)))
        sent.append((now, i))
        i += 1
        time.sleep(max(0.0, t0 + i / RATE_HZ - time.monotonic()))
    return sent


def matched(ros, pubs):
    ok = ros.wait_for(lambda: all(p.get_subscription_count() >= 1 for p in pubs), 30.0)
    time.sleep(0.3)  # let the subscriber side finish matching too
    return ok


def test_sigkill_loses_at_most_about_one_second_and_bag_recovers(ros, tmp_path):
    bag = tmp_path / "killed"
    node = ros.node("kill_publisher")
    pubs = [node.create_publisher(Float64, t.name, c.qos_profile(t)) for t in TOPICS]
    proc = start_recorder(bag)
    try:
        assert matched(ros, pubs), proc.stderr.read() if proc.poll() is not None else "no match"
        kill_time = []

        def kill():
            kill_time.append(time.monotonic())
            proc.send_signal(signal.SIGKILL)

        sent = publish_for(ros, pubs, 3.0, stop_at=[time.monotonic() + 2.5, kill])
        proc.wait(timeout=5.0)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == -signal.SIGKILL
    assert not (bag / "metadata.yaml").exists()  # killed before closing
    rc = subprocess.run([exe("bag_recover"), str(bag)], capture_output=True, text=True, timeout=60)
    assert rc.returncode == 0, rc.stderr
    info = br.bag_info(bag)
    assert br.validate_mcap(bag) == {n: t.count for n, t in info.topics.items()}
    before_kill = [(t, i) for t, i in sent if t < kill_time[0]]
    for topic in TOPICS:
        with br.open_bags(bag) as reader:
            conns = [x for x in reader.connections if x.topic == topic.name]
            values = [
                br.deserialize(d, x.msgtype, reader.typestore).data for x, _, d in reader.messages(conns)
            ]
        assert values == [float(i) for i in range(len(values))]  # a gap-free prefix of what was sent
        assert info.topics[topic.name].count == len(values)
        missing = [t for t, i in before_kill if i >= len(values)]
        print(
            f"{topic.name}: recovered {len(values)} of {len(before_kill)} sent before the kill, "
            f"lost {len(missing)}"
        )
        # flush every 0.5 s: what was lost was published in (about) the last second before the kill
        assert len(missing) <= 1.0 * RATE_HZ, (len(missing), len(before_kill))
        assert len(values) >= 0.5 * len(before_kill)


def test_sigint_finalises_the_bag_with_every_message(ros, tmp_path):
    bag = tmp_path / "stopped"
    node = ros.node("sigint_publisher")
    pubs = [node.create_publisher(Float64, t.name, c.qos_profile(t)) for t in TOPICS]
    proc = start_recorder(bag)
    try:
        assert matched(ros, pubs)
        sent = publish_for(ros, pubs, 1.0)
        time.sleep(0.5)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=5.0) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
    err = proc.stderr.read()
    assert "Traceback" not in err, err
    info = br.bag_info(bag)  # metadata.yaml written on SIGINT
    assert {n: t.count for n, t in info.topics.items()} == {t.name: len(sent) for t in TOPICS}
