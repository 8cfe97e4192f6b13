# Taxi turn prediction (learch_torch/tasks/taxi, thesis 9.5.2; docs/taxi.md). learch-train trains the MaxEnt
# per-segment cost (task.model=maxent, with learner.objective_kind=nll) through SoftGraphPlanner; the linear
# Gibbs / IOHC models (task.model=gibbs|iohc) have their own optimiser: python scripts/repro_taxi.py.
# data.root: a folder with network.json and {train,val,test}.json (scripts/make_taxi_data.py); null: generate.
_target_: learch_torch.tasks.taxi.TaxiTask
model: maxent           # maxent (learch-train) | gibbs | iohc (scripts/repro_taxi.py)
data:
  root: null
  generated:
    seed: ${seed}
    rows: 9
    cols: 9
    num_train: 250
    num_val: 100
    num_test: 250
temperature: 0.5
device: ${device}
