"""LADAR point-cloud classification (thesis 7.4.2): generated scanned scenes, per-point features, an AMN."""

from learch_torch.tasks.ladar.task import LadarModel, LadarTask

__all__ = ["LadarModel", "LadarTask"]
