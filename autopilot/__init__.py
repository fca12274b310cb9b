"""The autopilot: control laws, guidance, allocation, and the process that runs them."""
