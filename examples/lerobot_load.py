"""Open a `gyre export --format lerobot` directory with LeRobot's own `LeRobotDataset`.

Needs LeRobot's dataset code and PyTorch in the environment that runs it, not Gyre's: LeRobot
(`pip install lerobot`) or its standalone dataset package (`pip install lerobot-dataset`, module
`ledataset`). Not part of `make test`. Run:

    python examples/lerobot_load.py DIR [--pyav]

It prints what LeRobot finds: the episodes, the samples, the fps, one sample's features and
shapes, the tasks and the state's statistics. `--pyav` decodes the video with PyAV in place of
LeRobot's decoder (torchcodec, or torchvision's reader), for a machine where neither loads; it
checks each frame's time against the requested timestamp within LeRobot's tolerance, in float32
as LeRobot's decoders compare them.
"""

from __future__ import annotations

import argparse
import importlib
from pathlib import Path
from types import ModuleType

import av
import numpy as np
import torch


def lerobot_dataset_module() -> ModuleType:
    """LeRobot's module that defines LeRobotDataset, from whichever package is installed."""
    for name in ("lerobot.datasets.lerobot_dataset", "ledataset.datasets.lerobot_dataset"):
        try:
            return importlib.import_module(name)
        except ModuleNotFoundError:
            continue
    raise SystemExit("neither lerobot nor lerobot-dataset is installed")


def decode_with_pyav(
    video_path: Path | str, timestamps: list[float], tolerance_s: float, backend: str | None = None
) -> torch.Tensor:
    """The frames at `timestamps` as float RGB in [0, 1], channels first, as LeRobot's decoders
    return them; AssertionError for a timestamp no frame is within `tolerance_s` of."""
    with av.open(str(video_path)) as container:
        stream = container.streams.video[0]
        frames = [
            (float(frame.pts * stream.time_base), frame.to_ndarray(format="rgb24"))
            for frame in container.decode(stream)
        ]
    times = np.array([time_s for time_s, _ in frames], dtype=np.float32)
    chosen = []
    for wanted in np.array(timestamps, dtype=np.float32):
        nearest = int(np.argmin(np.abs(times - wanted)))
        assert abs(times[nearest] - wanted) <= tolerance_s, (video_path, wanted, times[nearest])
        chosen.append(torch.from_numpy(frames[nearest][1]).permute(2, 0, 1).float() / 255)
    return torch.stack(chosen)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("root", type=Path, help="the directory gyre export wrote")
    parser.add_argument("--pyav", action="store_true", help="decode the video with PyAV")
    args = parser.parse_args()
    module = lerobot_dataset_module()
    if args.pyav:
        module.decode_video_frames = decode_with_pyav
    dataset = module.LeRobotDataset("gyre/export", root=args.root)
    print(dataset)
    print(f"{dataset.num_episodes} episodes, {len(dataset)} samples at {dataset.fps:.3f} fps")
    sample = dataset[len(dataset) - 1]
    for name, value in sample.items():
        print(f"  {name}: {tuple(value.shape) if hasattr(value, 'shape') else value}")
    print(dataset.meta.tasks)
    print("observation.state mean:", dataset.meta.stats["observation.state"]["mean"])


if __name__ == "__main__":
    main()
