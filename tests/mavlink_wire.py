"""The tests' MAVLink wire: ids of the vehicle and ground stations, and round trips through
packed bytes (one pymavlink object packs, a fresh one parses), so field types, float32
rounding and addressing are those of the wire."""

from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

VEHICLE = (1, 1)
GCS = (255, 190)
OTHER_GCS = (254, 190)


def encoder(ids: tuple[int, int] = VEHICLE, file=None) -> mavlink2.MAVLink:
    """A MAVLink 2 object sending as ``ids``."""
    return mavlink2.MAVLink(file, srcSystem=ids[0], srcComponent=ids[1])


class Sink:
    def __init__(self) -> None:
        self.data = bytearray()

    def write(self, buf: bytes) -> None:
        self.data += buf


def wire(msgs: list, src: tuple[int, int] = VEHICLE) -> list:
    """Send ``msgs`` with an encoder of ids ``src`` and parse the bytes with a fresh parser;
    every message comes back, in order."""
    sink = Sink()
    enc = encoder(src, sink)
    for m in msgs:
        enc.send(m)
    if not sink.data:
        return []
    assert sink.data[0] == mavlink2.PROTOCOL_MARKER_V2
    parser = mavlink2.MAVLink(None)
    parser.robust_parsing = True
    out = parser.parse_buffer(bytes(sink.data)) or []
    assert [m.get_type() for m in out] == [m.get_type() for m in msgs]
    return out


def carry(msg, packer: mavlink2.MAVLink, parser: mavlink2.MAVLink):
    """One message packed by ``packer`` and parsed by ``parser``."""
    parsed = parser.parse_buffer(msg.pack(packer))
    assert parsed is not None and len(parsed) == 1 and parsed[0].get_type() == msg.get_type()
    return parsed[0]


class Wire:
    """A vehicle-side service and ground stations joined by packed bytes; a test's wire adds
    the service and its ``send``/``poll``."""

    def __init__(self) -> None:
        self.vehicle_mav = encoder(VEHICLE)
        self.gcs_mav = encoder(GCS)
        self.other_gcs_mav = encoder(OTHER_GCS)
        self._to_vehicle = encoder(VEHICLE)
        self._to_gcs = encoder(GCS)
        self.now = 0.0

    def to_vehicle(self, msg, sender=None):
        """GCS (``sender``, default ``gcs_mav``) -> vehicle: the message as the vehicle parses it."""
        return carry(msg, sender or self.gcs_mav, self._to_vehicle)

    def to_gcs(self, outs) -> list:
        """Vehicle -> GCS: the vehicle's messages as the GCS parses them."""
        return [carry(out, self.vehicle_mav, self._to_gcs) for out in outs]
