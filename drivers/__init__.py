"""Every wire, importing no project package: MAVLink links and the ``.tlog`` writer, the CAN
bus and DroneCAN framing, the generic Rerun sink and web viewer, process signals, and
starting, waiting for and stopping a child process."""
