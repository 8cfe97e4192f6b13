"""Overhead navigation: procedural imagery, experts, image features, Hamming loss, metrics, pictures."""

from learch_torch.tasks.navigation.task import GeneratedData, NavigationTask, generate_split

__all__ = ["GeneratedData", "NavigationTask", "generate_split"]
