"""What a vessel file's readers share: where the shipped vessel files are (``VESSEL_DIR``)
and the error a file that cannot be used raises (``VesselFileError``). ``core.vessel`` reads
the file, ``core.thruster_config`` its ``[[thrusters]]`` tables; both import this."""

from __future__ import annotations

from pathlib import Path

VESSEL_DIR = Path(__file__).resolve().parent / "vessels"


class VesselFileError(ValueError):
    """A vessel file that cannot be used; the message names the file and the field."""
