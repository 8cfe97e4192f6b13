"""OCR words in the layout of Taskar's ``letter.data``, the generated word set, and the English word list.

``letter.data`` holds one letter per line, tab separated::

    id  letter  next_id  word_id  position  fold  p_0 ... p_127

``id`` numbers the letters, ``next_id`` is the id of the word's next letter (-1 at the word's end), ``position``
counts the letters of a word from 1, ``fold`` (0-9) is the cross-validation fold of the word, and the 128
pixels (0/1) are the 16 x 8 letter image row by row. A word's letters are consecutive lines. Trailing tabs
(Taskar's file ends its lines with one) are allowed; anything else that breaks the layout is refused in one
line naming the file and line.
"""

from __future__ import annotations

import importlib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from learch_torch.tasks.data_config import check_counts
from learch_torch.tasks.ocr.glyphs import ALPHABET, HEIGHT, WIDTH, render_letters

FOLDS = 10
PIXELS = HEIGHT * WIDTH


@dataclass(frozen=True)
class OcrWords:
    """A word set.

    Attributes:
        words: the words (lowercase a-z), W of them.
        images: per word, its (L, 16, 8) uint8 0/1 letters.
        folds: (W,) int fold 0-9 of each word.
        ids: (W,) int word ids.
    """

    words: list[str]
    images: list[np.ndarray]
    folds: np.ndarray
    ids: np.ndarray

    def __len__(self) -> int:
        return len(self.words)

    def select(self, folds: Sequence[int]) -> OcrWords:
        """The words of the given folds, in order."""
        keep = np.nonzero(np.isin(self.folds, np.asarray(list(folds), dtype=np.int64)))[0]
        return OcrWords(
            [self.words[i] for i in keep], [self.images[i] for i in keep], self.folds[keep], self.ids[keep]
        )

    @property
    def letters(self) -> int:
        """The number of letters of all words."""
        return sum(len(w) for w in self.words)


@dataclass(frozen=True)
class GeneratedOcr:
    """The generated word set (``task.data.generated``; ``learch-make-data ocr``).

    Args:
        seed: seed of the word draw and of the writing.
        words: how many words (distinct, drawn from the most frequent English words of 3-12 letters).
        vocabulary: draw from the ``vocabulary`` most frequent such words (wordfreq's English list).
        distortion: scale of the elastic distortion (0: none; 1.5: the default hand).
    """

    seed: int = 0
    words: int = 1000
    vocabulary: int = 20000
    distortion: float = 1.5

    def __post_init__(self) -> None:
        check_counts(self, ("words", "vocabulary"))
        if self.words < 1:
            raise ValueError("task.data.generated.words must be at least 1, got 0")
        if self.words > self.vocabulary:
            raise ValueError(
                f"task.data.generated.words={self.words} exceeds vocabulary={self.vocabulary} (distinct words)"
            )
        d = self.distortion
        if isinstance(d, bool) or not isinstance(d, (int, float)) or not 0 <= d <= 5:
            raise ValueError(f"task.data.generated.distortion must be a number in [0, 5], got {d!r}")


def english_words(count: int, min_length: int = 3, max_length: int = 12) -> list[str]:
    """The ``count`` most frequent English words of ``min_length``-``max_length`` letters a-z (wordfreq).

    Raises:
        ImportError: wordfreq is missing (one line naming the extra).
        ValueError: fewer such words exist.
    """
    try:
        wordfreq = importlib.import_module("wordfreq")
    except ImportError:
        raise ImportError(
            "the generated OCR words need the English word list of wordfreq: pip install -e '.[ocr]' "
            "(or read your own letter.data with task.data.root=FILE)"
        ) from None
    out, seen = [], set()
    for w in wordfreq.top_n_list("en", 4 * count + 5000):
        if (
            min_length <= len(w) <= max_length
            and w.isascii()
            and w.isalpha()
            and w.islower()
            and w not in seen
        ):
            seen.add(w)
            out.append(w)
            if len(out) == count:
                return out
    raise ValueError(
        f"wordfreq's English list has only {len(out)} words of {min_length}-{max_length} letters"
    )


def generate(gen: GeneratedOcr) -> OcrWords:
    """Draw ``gen.words`` distinct words from the vocabulary and write each in a random writer's hand; folds
    are assigned round robin over the drawn order (about W / 10 words each)."""
    vocab = english_words(gen.vocabulary)
    rng = np.random.default_rng([gen.seed, 7])
    pick = rng.choice(len(vocab), size=gen.words, replace=False)
    words = [vocab[i] for i in pick]
    images = [
        render_letters(w, np.random.default_rng([gen.seed, 11, j]), gen.distortion)
        for j, w in enumerate(words)
    ]
    n = len(words)
    return OcrWords(words, images, np.arange(n) % FOLDS, np.arange(n))


def write_letter_data(path: str | Path, data: OcrWords) -> Path:
    """Write ``data`` as ``letter.data`` (the layout above); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    lines, next_id = [], 1
    for word, img, fold, wid in zip(data.words, data.images, data.folds, data.ids, strict=True):
        for pos, (c, letter) in enumerate(zip(word, img, strict=True), start=1):
            nid = next_id + 1 if pos < len(word) else -1
            pixels = "\t".join(map(str, letter.reshape(-1).astype(int)))
            lines.append(f"{next_id}\t{c}\t{nid}\t{int(wid)}\t{pos}\t{int(fold)}\t{pixels}")
            next_id += 1
    path.write_text("\n".join(lines) + "\n")
    return path


def _letter_line(path: Path, number: int, line: str) -> tuple[int, str, int, int, int, int, np.ndarray]:
    fields = line.rstrip("\n").rstrip("\t ").split("\t")
    where = f"{path}: line {number}"
    if len(fields) != 6 + PIXELS:
        raise ValueError(
            f"{where}: expected {6 + PIXELS} tab-separated fields (id, letter, next_id, word_id, position, fold and {PIXELS} pixels), got {len(fields)}"
        )
    try:
        lid, nid, wid, pos, fold = (int(fields[i]) for i in (0, 2, 3, 4, 5))
        pixels = np.array([int(v) for v in fields[6:]], dtype=np.uint8)
    except ValueError:
        raise ValueError(
            f"{where}: id, next_id, word_id, position, fold and the pixels must be integers"
        ) from None
    if fields[1] not in ALPHABET or len(fields[1]) != 1:
        raise ValueError(f"{where}: the letter must be one of a-z, got {fields[1]!r}")
    if not 0 <= fold < FOLDS:
        raise ValueError(f"{where}: fold must be 0-{FOLDS - 1}, got {fold}")
    if pixels.max(initial=0) > 1:
        raise ValueError(f"{where}: pixels must be 0 or 1")
    return lid, fields[1], nid, wid, pos, fold, pixels.reshape(HEIGHT, WIDTH)


def read_letter_data(path: str | Path) -> OcrWords:
    """Read a ``letter.data`` file (Taskar's, or one :func:`write_letter_data` wrote).

    Raises:
        FileNotFoundError: no such file.
        ValueError: one line naming the file and line: a field count, a non-integer, a letter outside a-z, a
            fold outside 0-9, a pixel not 0/1, or a word whose letters are not consecutive lines linked by
            ``next_id`` with consecutive positions and one word id and fold; or no letters at all.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path} does not exist (task.data.root: a letter.data file)")
    words, images, folds, ids = [], [], [], []
    cur: list[tuple[int, str, int, int, int, int, np.ndarray]] = []
    with path.open() as fh:
        for number, line in enumerate(fh, start=1):
            if not line.strip():
                continue
            rec = _letter_line(path, number, line)
            if cur:
                prev = cur[-1]
                if prev[2] != rec[0] or rec[3] != prev[3] or rec[5] != prev[5] or rec[4] != prev[4] + 1:
                    raise ValueError(
                        f"{path}: line {number}: letter {rec[0]} does not continue word {prev[3]} (the previous "
                        f"letter's next_id is {prev[2]}; a word's letters are consecutive lines with one word_id, "
                        "one fold and positions counting up)"
                    )
            cur.append(rec)
            if rec[2] == -1:
                words.append("".join(r[1] for r in cur))
                images.append(np.stack([r[6] for r in cur]))
                folds.append(rec[5])
                ids.append(rec[3])
                cur = []
    if cur:
        raise ValueError(f"{path}: the last word ({cur[-1][3]}) does not end (its last next_id is not -1)")
    if not words:
        raise ValueError(f"{path}: no letters")
    return OcrWords(words, images, np.asarray(folds, dtype=np.int64), np.asarray(ids, dtype=np.int64))
