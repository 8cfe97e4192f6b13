"""Notes on what was converted or left out while reading user data, as Python warnings of one category.

Readers call :func:`note` instead of printing: a library user sees ordinary ``UserWarning``s (filterable as
:class:`DataNote`), and the command-line tools print each as one ``note: ...`` line on stderr.
"""

from __future__ import annotations

import warnings


class DataNote(UserWarning):
    """Something in the user's data was converted (grayscale, RGBA, 16-bit images) or left out."""


def note(message: str) -> None:
    """Say ``message`` as a :class:`DataNote` warning (attributed to the reader's caller)."""
    warnings.warn(message, DataNote, stacklevel=3)
