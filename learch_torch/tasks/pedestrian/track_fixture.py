"""A small bring-your-own pedestrian data set in metres, to try ``task.data.format=tracks`` (docs/your_data.md).

    python -m learch_torch.tasks.pedestrian.track_fixture OUT

writes ``OUT/map.pgm`` + ``OUT/map.yaml`` (a ROS map: a 4 x 3.5 m room at 0.25 m per cell, origin (-1, -2) m,
walls around it and a table in the middle) and ``OUT/tracks.txt`` (``frame id x y`` at 2.5 fps: 12 people
and one walking down its left side; one repeats a frame, one ends on the table, which the reader drops with a note).
"""

from __future__ import annotations

import sys
from pathlib import Path

import cv2
import numpy as np

RESOLUTION, ORIGIN, FPS = 0.25, (-1.0, -2.0), 2.5
MAP_YAML = """image: map.pgm
resolution: 0.25
origin: [-1.0, -2.0, 0.0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
"""


def room() -> np.ndarray:
    """(14, 16) uint8 image, 255 free / 0 wall: walls on the border, a table at rows 5-8, columns 6-9."""
    img = np.zeros((14, 16), np.uint8)
    img[1:-1, 1:-1] = 255
    img[5:9, 6:10] = 0
    return img


def people() -> list[np.ndarray]:
    """(K, 2) positions in metres of each person, 0.3 m per frame: along the top and bottom aisles, and down
    the left side."""
    out = []
    for k in range(12):
        lane = (0.9, -1.4, 0.65, -1.65)[k % 4] + 0.02 * k
        xs = np.arange(-0.6, 2.7, 0.3)
        xs = xs if k % 2 == 0 else xs[::-1]
        out.append(np.stack([xs, np.full_like(xs, lane)], axis=1))
    down = np.arange(0.9, -1.7, -0.3)
    out.append(np.stack([np.full_like(down, -0.1), down], axis=1))
    return out


def write_fixture(folder: str | Path) -> dict[str, Path]:
    """Write the map and the tracks into ``folder``; the paths by name (``map``, ``image``, ``tracks``)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(folder / "map.pgm"), room())
    (folder / "map.yaml").write_text(MAP_YAML)
    lines = ["# frame id x y (metres), 2.5 fps"]
    for pid, xy in enumerate(people()):
        start = 3 * pid
        for i, (x, y) in enumerate(xy):
            lines.append(f"{start + i} {pid} {x:.3f} {y:.3f}")
            if pid == 5 and i == 2:  # a repeated frame
                lines.append(f"{start + i} {pid} {x:.3f} {y:.3f}")
    lines.append(f"{3 * 3 + len(people()[3])} 3 0.900 -0.300")  # person 3 ends on the table: in an obstacle
    (folder / "tracks.txt").write_text("\n".join(lines) + "\n")
    return {"map": folder / "map.yaml", "image": folder / "map.pgm", "tracks": folder / "tracks.txt"}


def main(argv: list[str] | None = None) -> int:
    """``python -m learch_torch.tasks.pedestrian.track_fixture OUT``: write the fixture into OUT."""
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1 or args[0].startswith("-"):
        print(
            __doc__.strip().splitlines()[0],
            "\nusage: python -m learch_torch.tasks.pedestrian.track_fixture OUT",
        )
        return 0 if args[:1] in (["-h"], ["--help"]) else 2
    for name, path in write_fixture(args[0]).items():
        print(f"{name}: {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
