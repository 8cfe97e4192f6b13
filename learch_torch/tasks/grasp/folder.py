"""The grasp data set on disk: ``ROOT/{train,val,test}/NAME.obj`` (or ``.stl``, ``.ply``, ``.off``, ``.glb``,
``.gltf``) + ``NAME.json``.

``NAME.json`` is ``{"grasps": [{"approach": [x, y, z], "roll": r, "spread": s, "standoff": d}, ...]}`` in the
mesh's frame: radians and metres, the approach a non-zero vector pointing towards the object centre (the centre
of the mesh's bounding box; it is normalised on reading). The preshape ranges are the task's preshape grid
(spread in [0, pi], standoff in [0, 0.07] m by default, any roll); a demonstration snaps to the nearest grid cell.
An optional ``"units": "mm"`` (or ``"cm"``, ``"m"``, the default) in ``NAME.json`` gives the mesh's length unit;
the mesh is scaled to metres with a note, and the grasps stay in metres. Generated sets also write
``NAME.expert.json`` with the hidden expert's epsilon of each demonstration.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from learch_torch.core.splits import SPLITS
from learch_torch.io.mesh_files import check_units
from learch_torch.tasks.common.files import read_json
from learch_torch.tasks.grasp.objects import MESH_SUFFIXES, GraspObject, load_mesh

__all__ = ["SPLITS", "Demonstration", "GraspRecord", "GraspFolder", "check_grasp"]


@dataclass(frozen=True)
class Demonstration:
    """One demonstrated grasp: unit ``approach`` (3,), ``roll``, ``spread`` (rad), ``standoff`` (m)."""

    approach: np.ndarray
    roll: float
    spread: float
    standoff: float

    def as_dict(self) -> dict[str, Any]:
        return {
            "approach": [round(float(v), 9) for v in self.approach],
            "roll": float(self.roll),
            "spread": float(self.spread),
            "standoff": float(self.standoff),
        }


@dataclass
class GraspRecord:
    """An object with its demonstrated grasps (one per approach direction)."""

    name: str
    obj: GraspObject
    grasps: list[Demonstration] = field(default_factory=list)
    expert: dict[str, Any] | None = None


def check_grasp(doc: object, where: str) -> Demonstration:
    """Validate one grasp entry; ``ValueError`` naming ``where`` and the key."""
    if not isinstance(doc, dict):
        raise ValueError(f'{where}: a grasp must be {{"approach": [x, y, z], "roll", "spread", "standoff"}}')
    missing = [k for k in ("approach", "roll", "spread", "standoff") if k not in doc]
    if missing:
        raise ValueError(f"{where}: missing {missing}")
    a = doc["approach"]
    if (
        not isinstance(a, (list, tuple))
        or len(a) != 3
        or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in a)
    ):
        raise ValueError(f"{where}: approach must be three finite numbers [x, y, z], got {a!r}")
    a = np.asarray(a, dtype=np.float64)
    n = float(np.linalg.norm(a))
    if n < 1e-9:
        raise ValueError(f"{where}: approach is the zero vector; give a direction towards the object centre")
    vals = {}
    for k in ("roll", "spread", "standoff"):
        v = doc[k]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ValueError(f"{where}: {k} must be a finite number, got {v!r}")
        vals[k] = float(v)
    return Demonstration(a / n, vals["roll"], vals["spread"], vals["standoff"])


def _units(doc: dict, meta: Path) -> str | None:
    """The mesh's ``units`` key of ``NAME.json`` (m, cm or mm; absent: m), checked."""
    units = doc.get("units")
    check_units(units, f"{meta} units")
    return units


class GraspFolder:
    """Reads and writes the folder format (the task's :class:`~learch_torch.core.task.DataFormat`)."""

    def read_split(self, root: str | Path, split: str) -> list[GraspRecord]:
        """All records of one split, sorted by name."""
        folder = Path(root) / split
        if not folder.is_dir():
            raise FileNotFoundError(
                f"{folder} does not exist: a grasp data root holds train/ and val/ (and optionally test/) folders"
            )
        meshes = sorted(p for p in folder.iterdir() if p.suffix.lower() in MESH_SUFFIXES)
        records = []
        for mesh in meshes:
            meta = mesh.with_suffix(".json")
            doc = read_json(meta, f"{mesh} has no grasps file {meta.name}")
            if not isinstance(doc, dict) or not isinstance(doc.get("grasps"), list) or not doc["grasps"]:
                raise ValueError(
                    f'{meta}: expected {{"grasps": [{{"approach": [x, y, z], "roll": r, "spread": s, '
                    '"standoff": d}, ...]}} with at least one grasp'
                )
            grasps = [check_grasp(g, f"{meta} grasps[{i}]") for i, g in enumerate(doc["grasps"])]
            expert_file = mesh.with_suffix(".expert.json")
            expert = (
                read_json(expert_file, f"{expert_file} does not exist") if expert_file.is_file() else None
            )
            records.append(GraspRecord(mesh.stem, load_mesh(mesh, _units(doc, meta)), grasps, expert))
        if not records:
            raise ValueError(f"{folder} holds no NAME.obj|stl|ply|off|glb|gltf + NAME.json pairs")
        return records

    def write_split(self, root: str | Path, split: str, records: Sequence[GraspRecord]) -> Path:
        """Write records in the folder format (meshes as OBJ)."""
        folder = Path(root) / split
        folder.mkdir(parents=True, exist_ok=True)
        for rec in records:
            rec.obj.mesh.export(folder / f"{rec.name}.obj")
            doc = {"grasps": [g.as_dict() for g in rec.grasps]}
            (folder / f"{rec.name}.json").write_text(json.dumps(doc, indent=1))
            if rec.expert is not None:
                (folder / f"{rec.name}.expert.json").write_text(json.dumps(rec.expert))
        return folder
