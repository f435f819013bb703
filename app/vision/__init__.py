"""Colour-blob vision: the ball and patch centroids, the height H, and per-revolution features."""
