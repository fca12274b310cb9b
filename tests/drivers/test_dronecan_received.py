"""``received_*``: what a Decoder returns for the frames of the matching ``encode_*``, without
the frames (the in-process link's CAN, tools/loopback.py). Checked against the real
encoder and Decoder over random and edge values, and ``f16_bits`` against dronecan's own
float16 conversion bit for bit."""

from __future__ import annotations

import math
import random

import pytest
from dronecan.transport import f16_from_f32, f32_from_f16

from drivers.dronecan_codec import (BATTERY_INFO_DTID, ESC_STATUS_DTID, FORCE_COMMAND_DTID, NODE_STATUS_DTID,
                                    RAW_COMMAND_DTID, CODECS, Decoder, Publication, f16_bits, f16_value,
                                    frames_of, received_of)


def _decoded(pub: Publication, tid: int):
    dec = Decoder()
    out = [m for m in (dec.feed(f) for f in frames_of(pub, tid)) if m is not None]
    assert len(out) == 1
    return out[0]


def _same(a, b) -> None:
    fa = {k: v for k, v in vars(a).items() if k != "timestamp_s"} if hasattr(a, "__dict__") else None
    fb = {k: v for k, v in vars(b).items() if k != "timestamp_s"} if hasattr(b, "__dict__") else None
    assert type(a) is type(b) and fa == fb, (fa, fb)


def _floats(rng: random.Random, n: int) -> list[float]:
    edge = [0.0, -0.0, 1e-8, -5.9e-8, 6.1e-5, 65504.0, 65519.99, 65520.0, -70000.0, 1e6, 29.36, 293.15, 0.125]
    return edge + [rng.choice((-1.0, 1.0)) * rng.lognormvariate(0.0, 6.0) for _ in range(n)]


def test_every_codec_is_one_of_the_five_types():
    assert set(CODECS) == {RAW_COMMAND_DTID, FORCE_COMMAND_DTID, ESC_STATUS_DTID, NODE_STATUS_DTID, BATTERY_INFO_DTID}


def test_received_equals_decoded_frames():
    rng = random.Random(7)
    fl = _floats(rng, 300)
    for i, v in enumerate(fl):
        tid = i % 32
        pubs = [
            Publication(RAW_COMMAND_DTID, ([rng.randint(-9000, 9000), int(v) % 8191, 0, -8191][: 1 + i % 4],), 10),
            Publication(RAW_COMMAND_DTID, ((rng.uniform(-9000.0, 9000.0), 0.4999, -8191.6),), 10),
            Publication(FORCE_COMMAND_DTID, (v, -v * 1.7), 10),
            Publication(ESC_STATUS_DTID, (i % 2, v * 100.0, abs(v), v, 293.15 + v, abs(v) % 150.0, i), 20),
            Publication(NODE_STATUS_DTID, (i * 7, i % 4, i % 8, i % 65536), 20),
            Publication(BATTERY_INFO_DTID, (abs(v), v, 293.15, abs(v) * 3.0, 960.0, abs(v) % 120.0, 1 | (i % 2) * 4,
                                            0, i), 21, {"average_power_10sec_W": v * 10.0,
                                                        "model_name": "SITL 13S Li-ion"}),
        ]
        for pub in pubs:
            _same(received_of(pub, tid), _decoded(pub, tid))


def test_received_refuses_what_the_encoder_refuses():
    for pub in (Publication(FORCE_COMMAND_DTID, (math.nan, 0.0), 10), Publication(RAW_COMMAND_DTID, ([],), 10),
                Publication(ESC_STATUS_DTID, (40, 0, 1.0, 1.0, 1.0, 0, 0), 20),
                Publication(NODE_STATUS_DTID, (0, 5, 0, 0), 20)):
        with pytest.raises(ValueError):
            frames_of(pub, 0)
        with pytest.raises(ValueError):
            received_of(pub, 0)


def test_f16_bits_is_dronecans_conversion():
    rng = random.Random(3)
    vals = [0.0, -0.0, math.inf, -math.inf, math.nan, 1e-45, 1e-40, 65504.0, 65520.0]
    for h in range(0, 0x7BFF, 3):      # every third finite float16, the midpoints to the next, a ulp either side
        a, b = f32_from_f16(h), f32_from_f16(h + 1)
        mid = 0.5 * (a + b)
        vals += [a, -a, mid, -mid, math.nextafter(mid, 0.0), math.nextafter(mid, math.inf)]
    vals += [rng.uniform(-7e4, 7e4) for _ in range(20000)]
    assert [f16_bits(v) for v in vals] == [f16_from_f32(v) for v in vals]


def test_f16_value_is_dronecans_conversion_for_every_float16():
    for h in range(1 << 16):
        a, b = f16_value(h), f32_from_f16(h)
        assert a == b or (math.isnan(a) and math.isnan(b)), hex(h)
        assert math.copysign(1.0, a) == math.copysign(1.0, b), hex(h)
