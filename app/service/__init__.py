"""The running service: the rig it owns, live fan-out to clients, and the fit worker."""
