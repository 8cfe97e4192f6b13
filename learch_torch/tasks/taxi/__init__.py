"""Taxi turn prediction (thesis 9.5.2): generated road networks, simulated drivers, the task."""

from learch_torch.planning.soft_elements import SoftGraphPlanner  # re-export: it lived in taxi/task.py
from learch_torch.tasks.taxi.task import TaxiTask

__all__ = ["SoftGraphPlanner", "TaxiTask"]
