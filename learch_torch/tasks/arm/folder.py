"""The arm data set on disk: ``ROOT/{train,val,test}/scenes/NAME.yaml|json`` + ``ROOT/{split}/trajectories.json``.

A scene file is what :func:`learch_torch.chomp.load_scene` reads (a list of boxes, or ``{boxes, meshes}``).
``trajectories.json`` is ``{"trajectories": [{"scene": NAME, "waypoints": [[q1, ..., q7], ...]}, ...]}``: joint
angles (rad) per waypoint, the first the start and the last the goal (at least 2 waypoints; any number, they
are resampled to the planner's by arc length in joint space). Entries may carry ``"seed"`` (the planner's noise
seed for that problem). Generated sets also write ``meta.json`` (the generator's settings and the hidden
preference).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from learch_torch.chomp.scene import Scene
from learch_torch.chomp.scene_files import load_scene
from learch_torch.core.splits import SPLITS
from learch_torch.tasks.common.files import read_json

__all__ = ["SPLITS", "ArmRecord", "ArmFolder", "check_waypoints"]

SCENE_SUFFIXES = (".yaml", ".yml", ".json", ".urdf")


@dataclass
class ArmRecord:
    """One scene with its demonstrated trajectories.

    Attributes:
        name: the scene's name (its file stem).
        scene: the boxes.
        trajectories: ``(T_k, 7)`` float64 joint angles per demonstration.
        seeds: planner seed per demonstration.
        params: generator parameters (generated scenes) or {}.
    """

    name: str
    scene: Scene
    trajectories: list[np.ndarray] = field(default_factory=list)
    seeds: list[int] = field(default_factory=list)
    params: dict[str, Any] = field(default_factory=dict)


def check_waypoints(
    waypoints: Any, where: str, lower: np.ndarray | None = None, upper: np.ndarray | None = None
) -> np.ndarray:
    """A ``(T, m)`` float64 array of joint angles, or a one-line ``ValueError`` naming ``where``.

    Args:
        waypoints: a list of at least 2 lists of m numbers.
        where: file and entry, for the message.
        lower, upper: ``(m,)`` joint limits (rad); m is their length (7 for the WAM).
    """
    m = 7 if lower is None else len(lower)
    if not isinstance(waypoints, (list, tuple)) or len(waypoints) < 2:
        raise ValueError(
            f"{where}: waypoints must be a list of at least 2 configurations of {m} joint angles"
        )
    for k, q in enumerate(waypoints):
        if not isinstance(q, (list, tuple)) or len(q) != m:
            n = len(q) if isinstance(q, (list, tuple)) else type(q).__name__
            raise ValueError(f"{where}: waypoint {k} has {n} joint values, the arm has {m} joints")
        for j, v in enumerate(q):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"{where}: waypoint {k} joint {j} must be a finite number, got {v!r}")
    arr = np.asarray(waypoints, dtype=np.float64)
    if lower is not None and upper is not None:
        bad = np.argwhere((arr < lower - 1e-6) | (arr > upper + 1e-6))
        if len(bad):
            k, j = (int(v) for v in bad[0])
            raise ValueError(
                f"{where}: waypoint {k} joint {j} = {arr[k, j]:.4f} rad is outside its limits "
                f"[{lower[j]:.4f}, {upper[j]:.4f}]"
            )
    return arr


class ArmFolder:
    """Reads and writes the folder format (the task's :class:`~learch_torch.core.task.DataFormat`).

    Args:
        lower, upper: joint limits the waypoints are checked against (None: only the joint count, 7).
    """

    def __init__(self, lower: np.ndarray | None = None, upper: np.ndarray | None = None) -> None:
        self.lower, self.upper = lower, upper

    def read_split(self, root: str | Path, split: str) -> list[ArmRecord]:
        """The records of one split, one per scene with at least one trajectory, sorted by scene name."""
        folder = Path(root) / split
        if not folder.is_dir():
            raise FileNotFoundError(
                f"{folder} does not exist: an arm data root holds train/ and val/ (and optionally test/) "
                "folders, each with scenes/NAME.yaml and trajectories.json"
            )
        scene_dir = folder / "scenes"
        files = (
            sorted(p for p in scene_dir.glob("*") if p.suffix.lower() in SCENE_SUFFIXES)
            if scene_dir.is_dir()
            else []
        )
        if not files:
            raise FileNotFoundError(f"{scene_dir} holds no scene files (NAME.yaml, NAME.json or NAME.urdf)")
        scenes: dict[str, Scene] = {}
        for p in files:
            if p.stem in scenes:
                raise ValueError(f"{p}: two scene files named {p.stem!r}")
            scenes[p.stem] = load_scene(str(p))
        tfile = folder / "trajectories.json"
        doc = read_json(tfile, f"{tfile} is missing: it lists the demonstrated trajectories")
        if (
            not isinstance(doc, dict)
            or not isinstance(doc.get("trajectories"), list)
            or not doc["trajectories"]
        ):
            raise ValueError(
                f'{tfile}: expected {{"trajectories": [{{"scene": NAME, "waypoints": [[q1, ..., q7], ...]}}, ...]}}'
            )
        records = {name: ArmRecord(name, s) for name, s in scenes.items()}
        for i, entry in enumerate(doc["trajectories"]):
            where = f"{tfile} trajectories[{i}]"
            if not isinstance(entry, dict) or "scene" not in entry or "waypoints" not in entry:
                raise ValueError(f"{where}: an entry needs 'scene' and 'waypoints'")
            name = str(entry["scene"])
            if name not in records:
                raise ValueError(f"{where}: unknown scene {name!r}; scenes in {scene_dir}: {sorted(records)}")
            q = check_waypoints(entry["waypoints"], where, self.lower, self.upper)
            seed = entry.get("seed", i)
            if isinstance(seed, bool) or not isinstance(seed, int):
                raise ValueError(f"{where}: seed must be an integer, got {seed!r}")
            records[name].trajectories.append(q)
            records[name].seeds.append(int(seed))
        return [r for r in records.values() if r.trajectories]

    def write_split(self, root: str | Path, split: str, records: Sequence[ArmRecord]) -> Path:
        """Write records in the folder format (scenes as YAML box lists)."""
        import yaml

        folder = Path(root) / split
        (folder / "scenes").mkdir(parents=True, exist_ok=True)
        entries = []
        for rec in records:
            (folder / "scenes" / f"{rec.name}.yaml").write_text(
                yaml.safe_dump(rec.scene.to_dict(), sort_keys=False)
            )
            for q, s in zip(rec.trajectories, rec.seeds, strict=True):
                entries.append({"scene": rec.name, "seed": int(s), "waypoints": np.round(q, 9).tolist()})
        (folder / "trajectories.json").write_text(json.dumps({"trajectories": entries}))
        return folder
