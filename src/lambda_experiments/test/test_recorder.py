"""Recorder node: a recorded bag opens with rosbags and a CRC-validating mcap reader; counts, types."""

import math

import numpy as np
from rclpy.parameter import Parameter
from sensor_msgs.msg import FluidPressure, JointState
from std_msgs.msg import Float64

from lambda_common import contract as c
from lambda_experiments import bag_reader as br
from lambda_experiments.recorder_node import RecorderNode

TOPICS = [c.JOINT_STATES, c.INTAKE_PRESSURE, c.EXHAUST_LAMBDA, c.WATERBRAKE_TORQUE_SETPOINT, c.LAMBDA_VIRTUAL]


def make_msg(topic, i):
    """Synthetic, exactly checkable value i on each topic."""
    if topic is c.JOINT_STATES:
        return JointState(
            name=list(c.JOINT_NAMES),
            velocity=[1600 * math.pi / 30 + i, 0.0, 3000.0 + i],
            effort=[300.0 + i, -5.0, 0.0],
        )
    if topic is c.INTAKE_PRESSURE:
        return FluidPressure(fluid_pressure=150e3 + i, variance=0.0)
    return Float64(data=1.5 + 0.001 * i)


def start_recorder(ros, tmp_path, names, **params):
    overrides = [
        Parameter("output_dir", value=str(tmp_path / "bag")),
        Parameter("topics", value=names),
        Parameter("discovery_period_s", value=0.2),
    ] + [Parameter(k, value=v) for k, v in params.items()]
    return ros.add(RecorderNode(context=ros.context, parameter_overrides=overrides))


def publishers(ros, topics):
    node = ros.node("synthetic_publisher")
    return {t.name: node.create_publisher(c.msg_class(t), t.name, c.qos_profile(t)) for t in topics}


def test_recorded_bag_opens_with_anyreader_and_crc_validating_mcap_reader(ros, tmp_path):
    pubs = publishers(ros, TOPICS)
    rec = start_recorder(ros, tmp_path, [t.name for t in TOPICS])
    assert ros.wait_for(lambda: all(p.get_subscription_count() >= 1 for p in pubs.values()), 10.0)
    counts = {
        c.JOINT_STATES.name: 40,
        c.INTAKE_PRESSURE.name: 30,
        c.EXHAUST_LAMBDA.name: 20,
        c.WATERBRAKE_TORQUE_SETPOINT.name: 3,
        c.LAMBDA_VIRTUAL.name: 25,
    }
    by_name = {t.name: t for t in TOPICS}
    for i in range(max(counts.values())):
        for name, n in counts.items():
            if i < n:
                pubs[name].publish(make_msg(by_name[name], i))
    total = sum(counts.values())
    assert ros.wait_for(lambda: rec.received == total, 10.0), rec.status_line()
    assert rec.written == rec.received
    bag = rec.bag_path
    rec.close_bag()

    info = br.bag_info(bag)
    assert info.version == 9 and info.storage == "mcap"
    assert {n: (t.msgtype, t.count) for n, t in info.topics.items()} == {
        n: (by_name[n].msg_type, k) for n, k in counts.items()
    }
    assert info.message_count == total
    # offered QoS of the publishers is in the metadata (DDS discovery carries no history depth)
    q = info.topics[c.INTAKE_PRESSURE.name].offered_qos
    assert len(q) == 1 and q[0]["reliability"] == "reliable" and q[0]["durability"] == "volatile"
    # mcap's CRC-validating reader: chunk CRCs are real (not 0) and match
    assert br.validate_mcap(bag) == counts
    from mcap.reader import make_reader
    from mcap.records import Chunk
    from mcap.stream_reader import StreamReader

    for f in bag.glob("*.mcap"):
        with f.open("rb") as fh:
            summary = make_reader(fh, validate_crcs=True).get_summary()
        assert all(ci.compression == "zstd" for ci in summary.chunk_indexes)
        with f.open("rb") as fh:
            chunks = [r for r in StreamReader(fh, emit_chunks=True).records if isinstance(r, Chunk)]
        assert chunks and all(ch.uncompressed_crc != 0 for ch in chunks)
    # rosbags AnyReader: same values in the same order per topic
    got = {n: [] for n in counts}
    with br.open_bags(bag) as reader:
        assert reader.message_count == total
        for conn, _t, data in reader.messages():
            m = reader.deserialize(data, conn.msgtype)
            got[conn.topic].append(m)
    engine = [m.velocity[0] - 1600 * math.pi / 30 for m in got[c.JOINT_STATES.name]]
    np.testing.assert_allclose(engine, np.arange(40), atol=1e-9)
    np.testing.assert_allclose([m.fluid_pressure for m in got[c.INTAKE_PRESSURE.name]], 150e3 + np.arange(30))
    np.testing.assert_allclose([m.data for m in got[c.LAMBDA_VIRTUAL.name]], 1.5 + 0.001 * np.arange(25))
    assert list(got[c.JOINT_STATES.name][0].name) == list(c.JOINT_NAMES)
