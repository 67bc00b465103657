"""The project DBC: J1939 layouts and scalings of the issue, PGN lookup, data ranges."""

import math

import can
import pytest

from can_gateway import dbc
from can_gateway.decoder import FrameDecoder
from can_gateway.quantities import DEFAULT_REFERENCE_TORQUE, RPM_TO_RAD_S

DB = dbc.load_database()

# (message, PGN, signal, SPN, scale, offset) straight from the issue / SAE J1939-71
J1939 = [
    ("EEC1", 61444, "EngSpeed", 190, 0.125, 0.0),
    ("EEC1", 61444, "ActualEngPercentTorque", 513, 1.0, -125.0),
    ("IC1", 65270, "EngIntakeManifold1Press", 102, 2.0, 0.0),
    ("IC1", 65270, "EngIntakeManifold1Temp", 105, 1.0, -40.0),
    ("TC", 65245, "EngTurbo1Speed", 103, 4.0, 0.0),
    ("AT1IG1", 61454, "AftrtrtmntIntakeNOx", 3216, 0.05, -200.0),
    ("AT1IG1", 61454, "AftrtrtmntIntakePrcntO2", 3217, 0.000514, -12.0),
]
LAB = ["LAMBDA_ANALYSER", "OPACITY_METER", "EM_COMMAND", "EM_FEEDBACK", "WB_SETPOINT", "WB_ACTUAL"]


@pytest.mark.parametrize("name,pgn,sig,spn,scale,offset", J1939)
def test_j1939_signals_have_the_standard_scaling(name, pgn, sig, spn, scale, offset):
    m = DB.get_message_by_name(name)
    assert m.is_extended_frame and m.length == 8
    assert dbc.pgn_of(m.frame_id) == pgn
    s = m.get_signal_by_name(sig)
    assert s.spn == spn
    assert s.scale == pytest.approx(scale) and s.offset == pytest.approx(offset)
    assert s.comment and f"SPN {spn}" in s.comment


def test_every_message_documents_cycle_time_limits_and_purpose():
    names = {m.name for m in DB.messages}
    assert {"EEC1", "IC1", "TC", "AT1IG1", *LAB} <= names
    for m in DB.messages:
        assert 10 <= m.cycle_time <= 1000, m.name
        assert m.comment, m.name
        for s in m.signals:
            assert s.minimum is not None and s.maximum is not None, (m.name, s.name)
            assert s.comment, (m.name, s.name)


def test_lookup_ignores_source_address_and_priority():
    idx = dbc.MessageIndex(DB)
    for m in DB.messages:
        for sa in (0x00, 0x17, 0xE5, 0xFD):
            for prio in (0, 3, 7):
                fid = dbc.frame_id(m, sa, prio)
                assert idx.lookup(fid, True) is m
        assert idx.lookup(m.frame_id & 0x7FF, False) is None  # 11-bit ids are other traffic


def test_pgn_of_pdu1_clears_destination_address():
    assert dbc.pgn_of(0x18EA00FF) == 0xEA00  # request PGN 59904 to global, from SA 0xFF
    assert dbc.pgn_of(0x18EA17FF) == 0xEA00  # ... to destination 0x17
    assert dbc.pgn_of(0x0CF00400) == 61444


@pytest.mark.parametrize(
    "raw,length,expected",
    [
        (0xFA, 8, dbc.RAW_OK),
        (0xFB, 8, dbc.RAW_RESERVED),
        (0xFE, 8, dbc.RAW_ERROR),
        (0xFF, 8, dbc.RAW_NOT_AVAILABLE),
        (0xFAFF, 16, dbc.RAW_OK),
        (0xFD12, 16, dbc.RAW_RESERVED),
        (0xFE00, 16, dbc.RAW_ERROR),
        (0xFF00, 16, dbc.RAW_NOT_AVAILABLE),
        (1, 2, dbc.RAW_OK),
        (2, 2, dbc.RAW_ERROR),
        (3, 2, dbc.RAW_NOT_AVAILABLE),
        (15, 4, dbc.RAW_NOT_AVAILABLE),
    ],
)
def test_j1939_data_ranges(raw, length, expected):
    assert dbc.classify_raw(raw, length) == expected


def _eec1(speed_raw, torque_raw, frac_raw=0xF, sa=0x00):
    data = bytes([0xF0 | 0x0, 0xFF, torque_raw, speed_raw & 0xFF, speed_raw >> 8, 0xFF, 0xFF, 0xFF])
    data = bytes([(frac_raw << 4) | 0x0]) + data[1:]
    return can.Message(arbitration_id=0x0C000000 | (61444 << 8) | sa, is_extended_id=True, data=data)


def test_hand_built_eec1_decodes_by_the_spn_definitions():
    dec = FrameDecoder(DB, reference_torque=2000.0)
    # 1600 rpm = 12800 * 0.125; 16 % = 141 - 125; fractional 3 * 0.125 %
    status, name, v = dec.decode(_eec1(12800, 141, 3, sa=0x21))
    assert (status, name) == ("decoded", "EEC1")
    assert v["N_e"] == pytest.approx(1600 * math.pi / 30)
    assert v["T_e"] == pytest.approx((16 + 0.375) / 100 * 2000.0)
    # fractional part "not available": integer percent only
    assert dec.decode(_eec1(12800, 141))[2]["T_e"] == pytest.approx(0.16 * 2000.0)


def test_not_available_and_error_values_are_counted_not_published():
    dec = FrameDecoder(DB)
    _, _, v = dec.decode(_eec1(0xFFFF, 0xFE))  # speed n/a, torque error indicator
    assert v == {}
    assert dec.counters.not_available == 1 and dec.counters.error_indicator == 1
    _, _, v = dec.decode(_eec1(0xFB00, 0xFB))  # reserved ranges
    assert v == {} and dec.counters.out_of_range == 2
    _, _, v = dec.decode(_eec1(0xFAFF, 250))  # top of the valid range is published
    assert v["N_e"] == pytest.approx(8031.875 * RPM_TO_RAD_S)
    assert v["T_e"] == pytest.approx(1.25 * DEFAULT_REFERENCE_TORQUE)


def test_status_qualifier_and_physical_limits():
    dec = FrameDecoder(DB)
    m = DB.get_message_by_name("OPACITY_METER")
    fid = m.frame_id & 0x1FFFFFFF

    def frame(raw_opacity, status):
        d = bytearray(b"\xff" * 8)
        d[0:2] = raw_opacity.to_bytes(2, "little")
        d[4] = 0xFC | status
        return can.Message(arbitration_id=fid, is_extended_id=True, data=bytes(d))

    assert dec.decode(frame(325, 1))[2] == {"opacity": pytest.approx(32.5)}
    assert dec.decode(frame(325, 3))[2] == {"opacity": pytest.approx(32.5)}  # status n/a: value used
    assert dec.decode(frame(325, 0))[2] == {} and dec.counters.not_valid == 1
    assert dec.decode(frame(325, 2))[2] == {} and dec.counters.error_indicator == 1
    assert dec.decode(frame(1001, 1))[2] == {} and dec.counters.out_of_range == 1  # 100.1 % > 100 %


def test_wrong_dlc_and_remote_frames_are_decode_errors():
    dec = FrameDecoder(DB)
    short = can.Message(arbitration_id=0x0CF00400, is_extended_id=True, data=b"\x00" * 7)
    remote = can.Message(arbitration_id=0x0CF00400, is_extended_id=True, is_remote_frame=True, dlc=8)
    assert dec.decode(short)[0] == "decode_error"
    assert dec.decode(remote)[0] == "decode_error"
    assert dec.counters.decode_errors == 2 and dec.counters.decoded == 0


def test_dbc_receive_filters_pass_dbc_pgns_from_any_source():
    flt = dbc.MessageIndex(DB).filters()
    bus = can.Bus(interface="virtual", channel="dbc_filter_test", can_filters=flt)
    tx = can.Bus(interface="virtual", channel="dbc_filter_test")
    try:
        tx.send(can.Message(arbitration_id=0x0CF00433, is_extended_id=True, data=bytes(8)))  # EEC1, SA 0x33
        tx.send(can.Message(arbitration_id=0x18FEF100, is_extended_id=True, data=bytes(8)))  # CCVS: not ours
        tx.send(can.Message(arbitration_id=0x123, data=bytes(8)))
        got = [bus.recv(0.1) for _ in range(3)]
        assert [m.arbitration_id for m in got if m is not None] == [0x0CF00433]
    finally:
        bus.shutdown()
        tx.shutdown()
