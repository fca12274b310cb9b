"""The MAVLink vocabulary every layer of the autopilot speaks: MAVLink's numbers and
ArduPilot Rover's modes (``enums``), mission items (``mission_items``). Data and checks
only: no links, no state; the lowest room of ``autopilot`` (``tests/system/test_layers.py``)."""
