"""Pedestrian prediction (thesis 9.5.3): generated office floor plans, jupedsim tracks, the folder format,
obstacle-map features, the MaxEnt task and pictures; the linear Gibbs / IOHC models live in learch_torch.iohc."""

from learch_torch.tasks.pedestrian.task import GeneratedData, PedestrianTask, generate_records

__all__ = ["GeneratedData", "PedestrianTask", "generate_records"]
