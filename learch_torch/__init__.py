"""learch-torch: nonlinear LEARCH (learning to search) in PyTorch.

Subpackages: ``planning`` (compiled A*/Dijkstra and element planners), ``core`` (task-agnostic learners and the
trainer), ``tasks`` (navigation, ...), ``chomp`` (arm motion optimisation), ``io`` (checkpoints, data sets,
logging), ``apps`` (train / predict / evaluate).
"""

__version__ = "0.1.0"
