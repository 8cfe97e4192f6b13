"""Planner exceptions."""


class NoPathError(RuntimeError):
    """The goal cannot be reached from the start: blocked cells (inf) or missing edges cut them apart."""
