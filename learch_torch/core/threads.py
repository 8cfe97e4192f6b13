"""The trainer's torch thread policy: :class:`~learch_torch.threads.ThreadGovernor` (kept in the package's top level,
which imports nothing of the package, so that the CHOMP planner can share it without knowing any learner)."""

from learch_torch.threads import ThreadGovernor

__all__ = ["ThreadGovernor"]
