"""Ground-station services: parameters, missions, modes (MAVLink)."""
