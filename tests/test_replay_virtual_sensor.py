"""Issue 9: replaying a recorded run into the virtual sensor reproduces the live /lambda/virtual trace.

Live: the plant simulator in lock-step (500 -> 300 N*m at 1 s: the ECU's partial fuel cut, so the
estimator follows a fast transient), the virtual sensor (``trigger: sample``, one estimate per joint-state
sample) and the recorder, composed in-process on a single-threaded executor.  Offline: the bag's
sensor topics (not ``/lambda/*``) are replayed with the replay node into a fresh virtual sensor;
its ``/lambda/virtual`` sequence must equal the live one, value for value and in order.

The replay runs in lock-step with the offline sensor (``lockstep_participants``): played on wall
time, a loaded machine's executor fell behind the sensor's 50-deep queues and CI got 141 of 200
estimates; in lock-step each step of bag time waits until the sensor took the step's samples.
"""

import numpy as np
from rclpy.parameter import Parameter

from lambda_common import contract as c
from lambda_experiments import bag_reader as br
from lambda_experiments.recorder_node import RecorderNode
from lambda_experiments.replay_node import ReplayNode
from lambda_plant_sim.plant_sim_node import PlantSimNode
from lambda_virtual_sensor.virtual_sensor_node import VirtualSensorNode

SENSORS = (c.JOINT_STATES, c.INTAKE_PRESSURE, c.INTAKE_TEMPERATURE)
N_PERIODS = 200  # 2 s at the plant's 100 Hz
T_DROP = 1.0


def _ov(values):
    return [Parameter(k, value=v) for k, v in values.items()]


def _collect(node, store):
    node.create_subscription(
        c.msg_class(c.LAMBDA_VIRTUAL),
        c.LAMBDA_VIRTUAL.name,
        lambda m: store.append(m.data),
        c.qos_profile(c.LAMBDA_VIRTUAL),
    )


def test_replayed_virtual_sensor_equals_the_live_trace(ros_single, tmp_path):
    ros = ros_single
    plant = ros.add(
        PlantSimNode(
            context=ros.context,
            parameter_overrides=_ov(
                {"lockstep": True, "seed": 5, "noise": True, "initial_speed_rpm": 1600.0, "initial_torque_nm": 500.0}
            ),
        )
    )
    live_vs = ros.add(VirtualSensorNode(context=ros.context))
    assert live_vs.get_parameter("trigger").value == "sample"  # the deterministic mode is the default
    rec = ros.add(
        RecorderNode(
            context=ros.context,
            parameter_overrides=_ov(
                {
                    "output_dir": str(tmp_path / "live"),
                    "topics": [t.name for t in (*SENSORS, c.LAMBDA_VIRTUAL)],
                    "discovery_period_s": 0.2,
                }
            ),
        )
    )
    probe = ros.node("replay_test_probe")
    live = []
    _collect(probe, live)
    sp = probe.create_publisher(
        c.msg_class(c.WATERBRAKE_TORQUE_SETPOINT),
        c.WATERBRAKE_TORQUE_SETPOINT.name,
        c.qos_profile(c.WATERBRAKE_TORQUE_SETPOINT),
    )
    assert ros.wait_for(lambda: sp.get_subscription_count() >= 1, 10.0)
    assert ros.wait_for(lambda: rec.bag_path is not None, 5.0)
    assert ros.wait_for(lambda: all(rec._received.get(t.name) is not None for t in SENSORS), 10.0), rec.status_line()
    ros.wait_for(lambda: False, 0.5)  # let the recorder's subscriptions match

    for k in range(N_PERIODS):
        sp.publish(c.msg_class(c.WATERBRAKE_TORQUE_SETPOINT)(data=500.0 if k * 0.01 < T_DROP else 300.0))
        n = len(live)
        assert plant.advance(1)
        ros.wait_for(lambda n=n: len(live) > n, 0.2)  # this period's estimate (lock-step)
    assert ros.wait_for(lambda: len(live) >= N_PERIODS - 2, 5.0)
    assert ros.wait_for(lambda: rec._received.get(c.LAMBDA_VIRTUAL.name, 0) >= len(live), 5.0), rec.status_line()
    bag = rec.bag_path
    rec.close_bag()
    for node in (plant, live_vs, rec, probe):
        ros.executor.remove_node(node)
        node.destroy_node()
    live = list(live)  # the live trace (the probe is gone: the offline outputs are not appended)

    recorded = list(br.iter_messages(bag, topics=[c.LAMBDA_VIRTUAL.name]))
    assert len(recorded) == len(live)
    n_js = sum(1 for _ in br.iter_messages(bag, topics=[c.JOINT_STATES.name]))
    assert n_js >= len(live)

    # offline: a fresh virtual sensor fed by the replay of the bag's sensor topics only, in lock-step
    offline_vs = ros.add(VirtualSensorNode(context=ros.context, parameter_overrides=_ov({"lockstep": True})))
    replayed = []
    sink = ros.node("replay_test_sink")
    _collect(sink, replayed)
    ros.add(
        ReplayNode(
            context=ros.context,
            parameter_overrides=_ov(
                {
                    "bags": [str(bag)],
                    "topics": [t.name for t in SENSORS],  # not /lambda/*: the estimate is recomputed
                    "rate": 100.0,  # an upper bound: each step waits for the sensor anyway
                    "lockstep_participants": ["virtual_sensor"],
                    "publish_clock": False,
                }
            ),
        )
    )
    assert ros.wait_for(lambda: len(replayed) >= len(live), 30.0), (len(replayed), len(live))
    assert offline_vs.published == len(live)
    lam = np.asarray(live)
    print(
        f"live /lambda/virtual: {len(live)} values ({lam.min():.3f}..{lam.max():.3f}); "
        f"replayed: {len(replayed)} values, identical: {replayed == live}"
    )
    assert replayed == live  # same values (bit for bit), same order
    assert lam.max() - lam.min() > 0.3  # a real transient (the 500 -> 300 N*m step), not a constant
