"""The command-line applications as plain functions of a config: ``train(cfg)``, ``predict(cfg)``,
``evaluate(cfg)``. ``learch_torch.cli`` wraps them with ``@hydra.main``."""
