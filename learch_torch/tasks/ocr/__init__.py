"""Handwritten word recognition (thesis 7.4.1): chain-structured MMSC on words in Taskar's ``letter.data``
layout, with a generator of handwriting-like words (docs/ocr.md)."""

from learch_torch.tasks.ocr.task import OcrTask

__all__ = ["OcrTask"]
