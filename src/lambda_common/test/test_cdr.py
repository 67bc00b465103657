"""lambda_common.cdr.FixedEncoder: packed CDR equals the serialiser's bytes for any values and shapes."""

import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lambda_common import intra
from lambda_common.cdr import FixedEncoder

finite = st.floats(allow_nan=False, width=64)  # infinities included: the bytes are exact either way
sec = st.integers(-(2**31), 2**31 - 1)
nsec = st.integers(0, 2**32 - 1)
names = st.lists(st.text(min_size=0, max_size=12), max_size=4)
STAMP = ("header.stamp.sec", "header.stamp.nanosec")


def _stamped(msg, s, ns):
    msg.header.stamp.sec, msg.header.stamp.nanosec = s, ns
    return msg


@settings(max_examples=150, deadline=None)
@given(
    sec,
    nsec,
    names,
    st.text(max_size=9),
    st.lists(finite, max_size=3),
    st.lists(finite, max_size=3),
    st.lists(finite, max_size=3),
    st.data(),
)
def test_joint_states_of_any_shape_pack_to_the_serialisers_bytes(s, ns, name, frame, pos, vel, eff, data):
    """Strings and sequence lengths from the template (empty sequences included: the applied
    command's JointState), numbers per call; the bytes equal intra.serialize's (tested against DDS)."""
    from sensor_msgs.msg import JointState

    template = JointState(name=name, position=pos, velocity=vel, effort=eff)
    template.header.frame_id = frame
    enc = FixedEncoder(template, (*STAMP, "velocity", "effort"))
    vel2 = data.draw(st.lists(finite, min_size=len(vel), max_size=len(vel)))
    eff2 = data.draw(st.lists(finite, min_size=len(eff), max_size=len(eff)))
    want = _stamped(JointState(name=name, position=pos, velocity=vel2, effort=eff2), s, ns)
    want.header.frame_id = frame
    assert enc.pack(s, ns, vel2, eff2) == intra.serialize(want)


@settings(max_examples=150, deadline=None)
@given(sec, nsec, finite, finite, finite)
def test_scalar_messages_pack_to_the_serialisers_bytes(s, ns, x, var, y):
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import FluidPressure, Temperature
    from std_msgs.msg import Float64

    fp = FixedEncoder(FluidPressure(), (*STAMP, "fluid_pressure", "variance"))
    assert fp.pack(s, ns, x, var) == intra.serialize(_stamped(FluidPressure(fluid_pressure=x, variance=var), s, ns))
    tm = FixedEncoder(Temperature(), (*STAMP, "temperature", "variance"))
    assert tm.pack(s, ns, y, var) == intra.serialize(_stamped(Temperature(temperature=y, variance=var), s, ns))
    clock = Clock()
    clock.clock.sec, clock.clock.nanosec = s, ns
    assert FixedEncoder(Clock(), ("clock.sec", "clock.nanosec")).pack(s, ns) == intra.serialize(clock)
    assert FixedEncoder(Float64(), ("data",)).pack(x) == intra.serialize(Float64(data=x))


def test_nested_sequences_and_strings_are_laid_out_from_the_template():
    """A sequence of messages with strings of odd lengths between integers, then doubles (the
    alignment after a string); the nested integer and the doubles variable."""
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    def msg(offset, data):
        m = Float64MultiArray(data=data)
        m.layout.dim = [
            MultiArrayDimension(label="rows", size=2, stride=6),
            MultiArrayDimension(label="c", size=3, stride=3),
        ]
        m.layout.data_offset = offset
        return m

    enc = FixedEncoder(msg(0, [0.0] * 6), ("layout.data_offset", "data"))
    for offset, data in ((0, [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]), (7, [-1e300, 0.5, 2.0, 1e-310, 0.0, -0.0])):
        assert enc.pack(offset, data) == intra.serialize(msg(offset, data))


def test_a_template_the_checker_cannot_serialise_is_refused(monkeypatch):
    """A template the reference serialiser refuses cannot have its layout checked: refused, and the
    caller publishes typed messages.  (diagnostic_msgs/DiagnosticStatus's ``byte`` level was such a
    template until ``intra.serialize`` took byte fields; it now packs, byte for byte.)"""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

    from lambda_common import intra

    diag = DiagnosticArray(status=[DiagnosticStatus(level=b"\x01", name="plant")])
    assert FixedEncoder(diag, STAMP).pack(3, 4) == intra.serialize(_stamped(diag, 3, 4))

    def refuse(msg):
        raise TypeError("no serialiser for this field")

    monkeypatch.setattr(intra, "serialize", refuse)
    with pytest.raises(ValueError, match="cannot serialise the template.*no serialiser"):
        FixedEncoder(diag, STAMP)


def test_bad_paths_lengths_and_values_are_refused_with_the_field_named():
    from sensor_msgs.msg import JointState

    with pytest.raises(ValueError, match="'velocty'"):
        FixedEncoder(JointState(velocity=[1.0]), ("velocty",))
    with pytest.raises(ValueError, match="'header.frame_id'"):  # a string is part of the shape, not a number
        FixedEncoder(JointState(), ("header.frame_id",))
    enc = FixedEncoder(JointState(velocity=[1.0, 2.0]), (*STAMP, "velocity"))
    with pytest.raises(ValueError, match="velocity: 3 values, the template has 2"):
        enc.pack(1, 2, [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="velocity: 1 values"):
        enc.pack(1, 2, (5.0,))
    with pytest.raises(TypeError):  # too few arguments
        enc.pack(1, 2)
    with pytest.raises(struct.error):  # a float for the int32 seconds
        enc.pack(1.5, 2, [1.0, 2.0])
    with pytest.raises(struct.error):  # nanoseconds out of uint32 range
        enc.pack(1, 2**32, [1.0, 2.0])
