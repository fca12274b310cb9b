"""STATUSTEXT: an operator's text as MAVLink messages.

Up to 50 characters go in one message (``id`` 0); a longer text is split into 50-character
chunks with a common non-zero ``id`` and ``chunk_seq`` 0, 1, ... (MAVLink 2). A text whose
length is a multiple of 50 gets an empty final chunk, since a receiver (MAVProxy)
recognises the last chunk by a NUL.
"""

from __future__ import annotations

from typing import Any

from autopilot.mavlink.enums import Severity

STATUSTEXT_LEN = 50
STATUSTEXT_MAX_CHUNKS = 256


def statustext_chunks(text: str) -> list[bytes]:
    """``text`` as STATUSTEXT payloads: one of <= 50 bytes, or 50-byte chunks ending with a
    shorter (possibly empty) one, at most 256 (longer texts are cut). Non-ASCII -> '?'."""
    data = text.encode("ascii", "replace")
    if len(data) <= STATUSTEXT_LEN:
        return [data]
    data = data[:STATUSTEXT_LEN * (STATUSTEXT_MAX_CHUNKS - 1)]
    chunks = [data[i:i + STATUSTEXT_LEN] for i in range(0, len(data), STATUSTEXT_LEN)]
    if len(chunks[-1]) == STATUSTEXT_LEN:
        chunks.append(b"")
    return chunks


class StatusText:
    """Builds STATUSTEXT messages with a pymavlink encoder ``mav``; numbers chunked texts."""

    def __init__(self, mav: Any) -> None:
        self._mav = mav
        self._text_id = 0

    def __call__(self, text: str, severity: int = Severity.INFO) -> list:
        chunks = statustext_chunks(text)
        if len(chunks) == 1:
            return [self._mav.statustext_encode(int(severity), chunks[0], 0, 0)]
        self._text_id = self._text_id % 0xFFFF + 1
        return [self._mav.statustext_encode(int(severity), c, self._text_id, i) for i, c in enumerate(chunks)]
