"""Tasks: each owns its world generator, features, loss field, metrics and pictures, and builds
:class:`~learch_torch.core.example.Example` objects for the task-agnostic learners."""
