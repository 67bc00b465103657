"""The plant simulator's output channels: packed CDR (separate processes) is the typed messages' bytes."""

from lambda_common import contract, intra
from lambda_model.parameters import load_parameters
from lambda_model.plant import HybridPlant
from lambda_plant_sim.outputs import OutputPublisher


class _Pub:
    def __init__(self, name, sent):
        self.name, self.sent = name, sent

    def publish(self, msg):
        self.sent.append((self.name, msg if isinstance(msg, bytes) else intra.serialize(msg)))


class _Node:
    def __init__(self, context):
        self.context, self.sent = context, []

    def create_publisher(self, _cls, name, _qos):
        return _Pub(name, self.sent)


class _Context:  # weak-referenceable, as rclpy.Context is
    pass


def _run(node, periods=12):
    p = load_parameters()
    plant = HybridPlant(p, noise=True, seed=3)
    plant.steady_state(1600.0, 300.0)
    out = OutputPublisher(node)
    out.set_rates(20.0, 50.0, 100.0)
    for k in range(periods):
        row, meas = plant.step_row(0.01)
        stamp = 10_000_000 * (k + 1) + 7
        out.publish_clock(stamp)
        out.publish_applied(stamp - 10_000_000, 1.25 * k)
        out.publish(row, meas, stamp, k, p)
    return out


def test_packed_outputs_are_the_typed_messages_bytes_in_the_same_order():
    raw_node, typed_ctx = _Node(object()), _Context()
    intra.enable(typed_ctx)  # on an in-process bus the channels publish typed messages
    typed_node = _Node(typed_ctx)
    raw, typed = _run(raw_node), _run(typed_node)
    assert all(ch.raw for ch in raw.ch.values())
    assert [k for k, ch in typed.ch.items() if ch.raw] == ["clock"]  # /clock always takes DDS
    assert raw_node.sent == typed_node.sent
    names = [n for n, _ in raw_node.sent]
    assert names.count(contract.JOINT_STATES.name) == 12 and names.count(contract.CLOCK.name) == 12
    assert names.count(contract.SIM_LAMBDA_CYLINDER.name) == 3  # every 5th period (20 Hz of 100 Hz)
    assert names.count(contract.EXHAUST_NOX.name) == 6  # every 2nd (50 Hz)
