"""Real cameras behind the Camera interface."""

from hardware.camera.opencv import OpenCVCamera, OpenCVCameraConfig

__all__ = ["OpenCVCamera", "OpenCVCameraConfig"]
