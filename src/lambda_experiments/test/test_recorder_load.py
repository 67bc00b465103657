"""Recorder under load (short form of bench/bench_recorder.py): written == received == published.

The issue's full figure (20,000 msg/s for 30 s) is in bench/bench_recorder.py; here 4 topics x 500 Hz
for 3 s (6,000 messages) against the recorder executable, checked through its diagnostics and bag.
"""

import os
import pathlib
import signal
import subprocess
import time

from ament_index_python.packages import get_package_prefix
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from lambda_common import contract as c
from lambda_experiments import bag_reader as br

TOPICS = [c.JOINT_STATES, c.LAMBDA_VIRTUAL, c.EXHAUST_LAMBDA, c.EM_COMMAND]
RATE_HZ = 500.0
DURATION_S = 3.0


def test_recorder_writes_every_received_message_under_load(ros, tmp_path):
    bag = tmp_path / "load"
    exe = pathlib.Path(get_package_prefix("lambda_experiments")) / "lib" / "lambda_experiments" / "recorder"
    topics = "[" + ",".join(t.name for t in TOPICS) + "]"
    proc = subprocess.Popen(
        [
            str(exe),
            "--ros-args",
            "-p",
            f"output_dir:={bag}",
            "-p",
            f"topics:={topics}",
            "-p",
            "discovery_period_s:=0.2",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    diag = {}

    def on_diag(msg):
        for st in msg.status:
            if st.name.endswith("recorder: recorder"):
                diag.update({kv.key: kv.value for kv in st.values})

    try:
        node = ros.node("load_publisher")
        node.create_subscription(DiagnosticArray, c.DIAGNOSTICS.name, on_diag, c.qos_profile(c.DIAGNOSTICS))
        pubs = [node.create_publisher(c.msg_class(t), t.name, c.qos_profile(t)) for t in TOPICS]
        assert ros.wait_for(lambda: all(p.get_subscription_count() >= 1 for p in pubs), 30.0)
        time.sleep(0.3)
        js = JointState(name=list(c.JOINT_NAMES), velocity=[167.5, 0.0, 3000.0], effort=[300.0, 0.0, 0.0])
        sent = 0
        t0 = time.monotonic()
        k = 0
        while time.monotonic() - t0 < DURATION_S:
            js.velocity[0] = float(k)
            pubs[0].publish(js)
            for p in pubs[1:]:
                p.publish(Float64(data=float(k)))
            sent += len(pubs)
            k += 1
            time.sleep(max(0.0, t0 + k / RATE_HZ - time.monotonic()))
        assert ros.wait_for(lambda: diag.get("received") == str(sent), 15.0), (diag, sent)
        assert diag["written"] == diag["received"]
        assert diag["write_errors"] == "0"
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=10.0) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
    info = br.bag_info(bag)
    assert info.message_count == sent
    assert {n: t.count for n, t in info.topics.items()} == {t.name: k for t in TOPICS}
    print(
        f"published {sent} in {DURATION_S} s ({sent / DURATION_S:.0f} msg/s): received {diag['received']}, "
        f"written {diag['written']}, in bag {info.message_count}"
    )
