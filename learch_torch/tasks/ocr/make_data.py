"""Generate a handwriting-like OCR word set (letter.data in Taskar's layout, and sample word pictures).

    learch-make-data ocr --out DIR [--words 6000] [--seed 0] [--distortion 1.5] [--pictures 5]

DIR gets letter.data (one 16x8 letter a line, 10 folds; docs/ocr.md) and words/WORD.png, pictures of the first
--pictures words of fold 9 written anew (for learch-predict). Use it with
``learch-train task=ocr task.data.root=DIR/letter.data``. Needs the ``ocr`` extra (wordfreq's word list).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np

from learch_torch import version_line
from learch_torch.tasks.common.data_maker import DataMakerParser
from learch_torch.tasks.ocr.glyphs import word_picture
from learch_torch.tasks.ocr.letters import GeneratedOcr, generate, write_letter_data


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    """Parse ``argv`` (default: the command line; ``prog`` names the command) and write the set; 0."""
    ap = DataMakerParser(prog=prog, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--version", action="version", version=version_line(prog or ap.prog))
    ap.add_argument("--out", required=True, help="the folder to write (letter.data, words/)")
    ap.add_argument("--words", type=int, default=6000, help="words in all (10 folds)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the generator")
    ap.add_argument("--distortion", type=float, default=1.5, help="scale of the elastic distortion (0: none)")
    ap.add_argument("--pictures", type=int, default=5, help="word pictures to write into words/")
    a = ap.parse_args(argv)
    if a.pictures < 0 or a.words < 1:
        raise ValueError(f"--words must be >= 1 and --pictures >= 0, got {a.words} and {a.pictures}")
    gen = GeneratedOcr(seed=a.seed, words=a.words, vocabulary=max(20000, a.words), distortion=a.distortion)
    data = generate(gen)
    out = Path(a.out)
    path = write_letter_data(out / "letter.data", data)
    pics = out / "words"
    pics.mkdir(parents=True, exist_ok=True)
    chosen = [w for w, f in zip(data.words, data.folds, strict=True) if f == 9][: a.pictures]
    for j, word in enumerate(chosen):
        cv2.imwrite(
            str(pics / f"{word}.png"),
            word_picture(word, np.random.default_rng([a.seed, 13, j]), a.distortion),
        )
    print(
        f"wrote {path}: {len(data)} words, {data.letters} letters in 10 folds; {len(chosen)} pictures in {pics}"
    )
    return 0
