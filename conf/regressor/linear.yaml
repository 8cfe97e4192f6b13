# A linear direction bias + w . x fitted to the impulses by weighted least squares. With learner=additive this is
# the linear-MMP baseline of thesis 6.4.2 (functional gradient boosting of linear hypotheses, costs truncated).
_target_: learch_torch.core.regressors.LinearRegressor
ridge: 1.0e-06
