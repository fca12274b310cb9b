"""Software-in-the-loop simulation: vessel dynamics, environment, sensors, thrusters."""
