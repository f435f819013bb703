"""Tests for the real-hardware drivers, run against emulated devices."""
