"""Taxi turn prediction (thesis 9.5.2): generated road networks, simulated drivers, the task."""

from learch_torch.tasks.taxi.task import SoftGraphPlanner, TaxiTask

__all__ = ["SoftGraphPlanner", "TaxiTask"]
