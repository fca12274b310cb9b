"""Every wire: MAVLink links, the CAN bus and DroneCAN framing, geodesy at the MAVLink
edge, process signals."""
