"""Rigs: the rig file, the drivers it names, and simulated rigs run through the loop."""
