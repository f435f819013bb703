"""The running service: the rig it owns, live fan-out to clients, and the fit worker.

The codec (PyAV), Arrow and Foxglove's writer are imported by the calls that need them (a
dataset, an MCAP file, a re-vision), not when the server starts: a server that never exports
holds about 60 MB less (issue 25: ≤ 300 MB while it serves a fit). The video is encoded in a
process of its own (app.storage.video_encoder).
"""
