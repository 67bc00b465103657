"""Fuzz the pure decode core: 100,000 seeded random frames, every rejection accounted for."""

import math

import can
import numpy as np

from can_gateway import dbc
from can_gateway.decoder import FrameDecoder
from can_gateway.quantities import QUANTITIES

N_FRAMES = 100_000


def _pgn(can_id):  # independent of can_gateway.dbc.pgn_of
    pf = (can_id >> 16) & 0xFF
    return ((can_id >> 8) & 0x3FF00) if pf < 240 else ((can_id >> 8) & 0x3FFFF)


def test_fuzz_frames_never_raise_publish_only_valid_values_and_account_every_rejection():
    db = dbc.load_database()
    dec = FrameDecoder(db)
    limits = dec.quantity_limits()
    dbc_pgns = {_pgn(m.frame_id): m.name for m in db.messages}
    per_message = {}
    for q in QUANTITIES:
        per_message[q.message] = per_message.get(q.message, 0) + 1
    dbc_ids = [m.frame_id & 0x1FFFFFFF for m in db.messages]

    rng = np.random.default_rng(20240611)
    kind = rng.integers(0, 100, N_FRAMES)
    payload = rng.integers(0, 256, (N_FRAMES, 8), dtype=np.uint8)
    # bias payloads towards J1939 special ranges so those paths are hit often
    special = rng.random((N_FRAMES, 8)) < 0.15
    payload[special] = rng.choice(np.array([0xFA, 0xFB, 0xFE, 0xFF], dtype=np.uint8), special.sum())
    dlcs = rng.integers(0, 9, N_FRAMES)
    sas = rng.integers(0, 256, N_FRAMES)
    prios = rng.integers(0, 8, N_FRAMES)
    picks = rng.integers(0, len(dbc_ids), N_FRAMES)
    rand_ext = rng.integers(0, 1 << 29, N_FRAMES)
    rand_std = rng.integers(0, 1 << 11, N_FRAMES)

    expect = {"unknown": 0, "decode_errors": 0, "decoded": 0, "error_frames": 0}
    expect_quantities = 0
    published = 0
    for i in range(N_FRAMES):
        k = kind[i]
        if k < 55:  # a DBC parameter group from any source address and priority
            cid = (int(prios[i]) << 26) | (dbc_ids[picks[i]] & 0x03FFFF00) | int(sas[i])
            ext, dlc = True, (8 if k < 40 else int(dlcs[i]))
        elif k < 85:
            cid, ext, dlc = int(rand_ext[i]), True, int(dlcs[i])
        elif k < 97:
            cid, ext, dlc = int(rand_std[i]), False, int(dlcs[i])
        else:
            cid, ext, dlc = 0, True, 8
        remote = k in (53, 54)
        error = k >= 97
        msg = can.Message(
            arbitration_id=(0x40 if k == 99 else 0x04) if error else cid,
            is_extended_id=ext,
            is_error_frame=error,
            is_remote_frame=remote,
            dlc=dlc,
            data=None if remote else payload[i, :dlc].tobytes(),
        )
        status, name, values = dec.decode(msg)  # must never raise
        # independent oracle of the frame's fate
        if error:
            expect["error_frames"] += 1
            assert status == "error_frame"
        elif not ext or _pgn(cid) not in dbc_pgns:
            expect["unknown"] += 1
            assert status == "unknown"
        elif remote or dlc != 8:
            expect["decode_errors"] += 1
            assert status == "decode_error" and name == dbc_pgns[_pgn(cid)]
        else:
            expect["decoded"] += 1
            assert status == "decoded" and name == dbc_pgns[_pgn(cid)]
            expect_quantities += per_message.get(name, 0)
        for key, v in values.items():
            lo, hi = limits[key]
            assert math.isfinite(v), (key, v, msg)
            assert lo - 1e-9 <= v <= hi + 1e-9, (key, v, lo, hi, msg)
        published += len(values)

    c = dec.counters
    assert c.rx == N_FRAMES
    for key, n in expect.items():
        assert getattr(c, key) == n, key
    assert c.rx == c.unknown + c.error_frames + c.decode_errors + c.decoded
    assert c.bus_off_frames == int(np.sum(kind == 99))
    # every quantity of every decoded frame is either published or counted with its reason
    assert c.published == published
    assert (
        c.published + c.not_available + c.error_indicator + c.not_valid + c.out_of_range == expect_quantities
    )
    # the fuzz reached every path
    assert (
        min(c.published, c.not_available, c.error_indicator, c.not_valid, c.out_of_range, c.decode_errors)
        > 100
    )
