"""Gyre: learning optimal visual-servo controllers for a ball-swinging arm from camera images."""
