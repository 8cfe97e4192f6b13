"""The navigation data set on disk: ``ROOT/{train,val,test}/NAME.png`` + ``NAME.json``.

``NAME.png`` (or ``.jpg``/``.jpeg``/``.bmp``/``.tif``, any case) is an overhead image; ``NAME.json`` is
``{"paths": [[[row, col], ...], ...]}``, each path 8-connected inside the image. Optionally ``NAME.cost.npy``
holds the hidden (H, W) cost map of a generated world, which enables the cost-ratio metric; user data does
without it.

Nothing is skipped in silence: a demonstrations file without its image, an image without its demonstrations,
two images of one name or a bad cost map are errors naming the file; files of other kinds are reported as
ignored, and grayscale, RGBA and 16-bit images are converted to 8-bit RGB with a note
(:class:`learch_torch.io.notes.DataNote`).
"""

from __future__ import annotations

import json
import numbers
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from learch_torch.io.notes import note

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")
COST_SUFFIX = ".cost.npy"


@dataclass(frozen=True)
class NavigationRecord:
    """One image with its demonstrations.

    Attributes:
        name: file stem.
        image: (H, W, 3) uint8 RGB.
        paths: list of (K, 2) int64 demonstrated paths.
        hidden_costs: (H, W) float64 ground-truth costs, if known.
    """

    name: str
    image: np.ndarray
    paths: list[np.ndarray]
    hidden_costs: np.ndarray | None = None


def read_image(path: str | Path) -> np.ndarray:
    """(H, W, 3) uint8 RGB image from a file, with a clear error when it cannot be read.

    Grayscale images are replicated to three channels, an alpha channel is dropped and 16-bit images are scaled
    to 8 bits; each conversion is said as a :class:`~learch_torch.io.notes.DataNote`.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(
            f"image {path} does not exist" if not path.exists() else f"image {path} is not a file"
        )
    raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if raw is None:
        raise ValueError(f"{path} is not a readable image (PNG/JPEG expected)")
    done = []
    if raw.dtype == np.uint16:
        raw = ((raw.astype(np.float32) + 128.0) / 257.0).astype(np.uint8)
        done.append("16-bit values scaled to 8 bits")
    elif raw.dtype != np.uint8:
        raise ValueError(f"{path} has {raw.dtype} pixels; give an 8- or 16-bit image (PNG/JPEG)")
    if raw.ndim == 3 and raw.shape[2] == 1:
        raw = raw[..., 0]
    if raw.ndim == 2:
        rgb = cv2.cvtColor(raw, cv2.COLOR_GRAY2RGB)
        done.append("grayscale converted to RGB (three equal channels)")
    elif raw.ndim == 3 and raw.shape[2] == 4:
        opaque = bool((raw[..., 3] == 255).all())
        rgb = cv2.cvtColor(raw, cv2.COLOR_BGRA2RGB)
        done.append("alpha channel dropped" + ("" if opaque else " (transparent pixels keep their colour)"))
    elif raw.ndim == 3 and raw.shape[2] == 3:
        rgb = cv2.cvtColor(raw, cv2.COLOR_BGR2RGB)
    else:
        raise ValueError(f"{path} has shape {raw.shape}; give a grayscale, RGB or RGBA image")
    if done:
        note(f"{path}: {'; '.join(done)}")
    return rgb


def _is_int(x: object) -> bool:
    return isinstance(x, numbers.Integral) and not isinstance(x, (bool, np.bool_))


def check_path(path: object, shape: tuple[int, int], where: str) -> np.ndarray:
    """Validate a demonstrated path: a list of >= 2 [row, col] cells inside ``shape``, 8-connected, moving
    at every step (no cell repeated twice in a row)."""
    if isinstance(path, np.ndarray):
        path = path.tolist()
    expected = "a path must be a list of at least two [row, col] integer pairs"
    if not isinstance(path, (list, tuple)) or len(path) < 2:
        raise ValueError(f"{where}: {expected}, got {_short(path)}")
    for k, cell in enumerate(path):
        if not isinstance(cell, (list, tuple)) or len(cell) != 2 or not all(_is_int(x) for x in cell):
            raise ValueError(f"{where}: cell {k} is {_short(cell)}; {expected}")
    arr = np.asarray(path, dtype=np.int64)
    _check_inside(arr, shape, where)
    _check_steps(arr, where)
    steps = np.abs(np.diff(arr, axis=0)).max(axis=1)
    if np.any(steps == 0):
        k = int(np.argmax(steps == 0))
        raise ValueError(
            f"{where}: cells {k} and {k + 1} are both {arr[k].tolist()}; a path moves at every step, so "
            "remove the repeated cell"
        )
    return arr


def _inside(arr: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    return (arr[:, 0] >= 0) & (arr[:, 0] < shape[0]) & (arr[:, 1] >= 0) & (arr[:, 1] < shape[1])


def _check_inside(arr: np.ndarray, shape: tuple[int, int], where: str) -> None:
    """A ValueError naming the first cell outside the image; it says "swap" when the path fits only as [x, y]."""
    inside = _inside(arr, shape)
    if inside.all():
        return
    k = int(np.argmin(inside))
    head = f"{where}: cell {k} {arr[k].tolist()} lies outside the image of shape {tuple(shape)} (rows, cols)"
    if _inside(arr[:, ::-1], shape).all():
        raise ValueError(
            f"{head}; paths are [row, col] and this one fits only as [x, y]: swap the two numbers of every cell"
        )
    raise ValueError(
        f"{head}; paths are [row, col] cells with 0 <= row < {shape[0]} and 0 <= col < {shape[1]}"
    )


def _check_steps(arr: np.ndarray, where: str) -> None:
    """A ValueError at the first step between cells that are not 8-neighbours (how many steps jump, too)."""
    jumps = np.abs(np.diff(arr, axis=0)).max(axis=1) > 1
    if not jumps.any():
        return
    k = int(np.argmax(jumps))
    n, m = int(jumps.sum()), len(jumps)
    what = (
        f"{n} of its {m} steps jump over cells: it looks like waypoints or another scale, not cells; give every "
        "cell the path passes through"
        if 2 * n > m
        else f"{n} of its {m} steps jump over cells"
    )
    raise ValueError(
        f"{where}: cells {k} {arr[k].tolist()} and {k + 1} {arr[k + 1].tolist()} are not neighbours; paths must "
        f"be 8-connected [row, col] cells ({what})"
    )


def _short(x: object, limit: int = 60) -> str:
    s = repr(x)
    return s if len(s) <= limit else s[: limit - 3] + "..."


def read_hidden_costs(path: Path, shape: tuple[int, int]) -> np.ndarray:
    """(H, W) float64 hidden costs from ``NAME.cost.npy``: finite, > 0 and of the image's shape."""
    fix = "fix it or delete it (it is optional: without it there is no cost ratio)"
    try:
        arr = np.load(path, allow_pickle=False)
    except Exception as exc:  # numpy raises ValueError, OSError, EOFError, UnpicklingError on bad files
        raise ValueError(
            f"{path} is not a NumPy .npy array ({type(exc).__name__}); {fix}, e.g. write it with numpy.save"
        ) from None
    if not isinstance(arr, np.ndarray) or arr.dtype.kind not in "iuf":
        raise ValueError(f"{path}: expected a real-valued (H, W) array, got dtype {arr.dtype}; {fix}")
    if arr.shape != tuple(shape):
        raise ValueError(f"{path}: shape {arr.shape} differs from the image's {tuple(shape)}; {fix}")
    arr = arr.astype(np.float64)
    bad = ~(np.isfinite(arr) & (arr > 0))
    if bad.any():
        nan = int(np.isnan(arr).sum())
        what = f"{nan} of {arr.size} values are NaN" if nan else f"{int(bad.sum())} values are <= 0 or inf"
        raise ValueError(f"{path}: {what}; hidden costs must be finite and > 0; {fix}")
    return arr


def _scan(folder: Path) -> tuple[dict[str, Path], dict[str, Path], dict[str, Path], list[str]]:
    """Files of a split folder by kind: images, demonstrations and cost maps by stem, and the rest by name."""
    images: dict[str, Path] = {}
    metas: dict[str, Path] = {}
    costs: dict[str, Path] = {}
    other: list[str] = []
    for f in sorted(folder.iterdir()):
        if f.name.startswith("."):
            continue  # hidden files (.DS_Store, editors' swap files)
        if not f.is_file():
            other.append(f.name + "/")
        elif f.name.endswith(COST_SUFFIX):
            costs[f.name[: -len(COST_SUFFIX)]] = f
        elif f.suffix == ".json":
            metas[f.stem] = f
        elif f.suffix.lower() in IMAGE_SUFFIXES:
            if f.stem in images:
                raise ValueError(
                    f"{images[f.stem]} and {f.name} share the name {f.stem!r}; keep one image per NAME.json"
                )
            images[f.stem] = f
        else:
            other.append(f.name)
    return images, metas, costs, other


def read_split(root: str | Path, split: str) -> list[NavigationRecord]:
    """All records of one split, sorted by name."""
    folder = Path(root) / split
    if not folder.is_dir():
        raise FileNotFoundError(
            f"{folder} does not exist: a navigation data root holds train/ and val/ (and optionally test/) folders"
        )
    images, metas, costs, other = _scan(folder)
    for stem, meta in metas.items():
        if stem not in images:
            raise FileNotFoundError(
                f"{meta} has no image beside it ({stem}.png or .jpg); add the image or move {meta.name} out of "
                f"{folder}"
            )
    for stem, cost_file in costs.items():
        if stem not in images:
            raise FileNotFoundError(
                f"{cost_file} has no image {stem}.png beside it; add the image or remove it"
            )
    if other:
        shown = ", ".join(other[:3]) + (f" and {len(other) - 3} more" if len(other) > 3 else "")
        note(f"{folder}: ignored {len(other)} entries that are not NAME.png/.jpg + NAME.json: {shown}")
    records = []
    for stem, img_file in images.items():
        meta = metas.get(stem)
        if meta is None:
            raise FileNotFoundError(f"{img_file} has no demonstrations file {stem}.json")
        image = read_image(img_file)
        try:
            doc = json.loads(meta.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise ValueError(f"{meta}: invalid JSON ({exc})") from None
        if not isinstance(doc, dict) or not isinstance(doc.get("paths"), list) or not doc["paths"]:
            raise ValueError(f'{meta}: expected {{"paths": [[[row, col], ...], ...]}} with at least one path')
        extra = sorted(set(doc) - {"paths"})
        if extra:
            note(f"{meta}: ignored keys {extra} (only 'paths' is read)")
        paths = [check_path(p, image.shape[:2], f"{meta} path {i}") for i, p in enumerate(doc["paths"])]
        hidden = read_hidden_costs(costs[stem], image.shape[:2]) if stem in costs else None
        records.append(NavigationRecord(stem, image, paths, hidden))
    if not records:
        raise ValueError(f"{folder} holds no NAME.png + NAME.json pairs")
    return records


def write_split(root: str | Path, split: str, records: list[NavigationRecord]) -> Path:
    """Write records in the folder format (hidden costs too, when present)."""
    folder = Path(root) / split
    folder.mkdir(parents=True, exist_ok=True)
    for rec in records:
        target = folder / f"{rec.name}.png"
        if not cv2.imwrite(str(target), cv2.cvtColor(rec.image, cv2.COLOR_RGB2BGR)):
            raise OSError(f"could not write {target}")
        doc = {"paths": [np.asarray(p).tolist() for p in rec.paths]}
        (folder / f"{rec.name}.json").write_text(json.dumps(doc))
        if rec.hidden_costs is not None:
            np.save(folder / f"{rec.name}.cost.npy", rec.hidden_costs.astype(np.float32))
    return folder
