"""Planner exceptions."""


class NoPathError(RuntimeError):
    """The goal cannot be reached from the start: blocked cells (inf) or missing edges cut them apart."""


class SoftPlanDivergedError(ValueError):
    """The MaxEnt path sum is infinite: the costs are too small for the temperature.

    Raised by the soft element planners of :mod:`learch_torch.planning.soft_elements` (grid and graph) and by the
    tasks that plan with them; the message names the temperature.
    """
