"""Drivers behind two small interfaces (servo bus, camera): real devices and the simulated rig."""
