# Taxi turn prediction (learch_torch/tasks/taxi, thesis 9.5.2; docs/taxi.md). learch-train trains the MaxEnt
# per-segment cost (task.model=maxent, with learner.objective_kind=nll) through SoftGraphPlanner; the linear
# Gibbs / IOHC models (task.model=gibbs|iohc) are fitted by the task itself (task.fit; trainer.iterations
# iterations; the learner is then unused). python scripts/repro_taxi.py compares them all (Table 9.2).
# data.root: a folder with network.json and {train,val,test}.json (scripts/make_taxi_data.py); null: generate.
_target_: learch_torch.tasks.taxi.TaxiTask
model: maxent           # maxent (a LEARCH cost function: the learner) | gibbs | iohc (fitted by the task: task.fit)
features: basic         # basic: 6 per segment | full: plus a unique cost per segment (the thesis' Full models)
turn_features: false    # true: plan on the line graph with turn costs (turn angle; left / straight / right / U-turn bins; docs/taxi.md)
data:
  root: null              # a folder with network.json and {train,val,test}.json; null: generate (data.generated)
  format: folder          # folder (network.json + SPLIT.json) | osm: network.osm|.graphml + SPLIT/ GPS traces (GPX, CSV); docs/your_data.md; pip install -e '.[osm]'
  matching:               # format=osm only: the HMM map matcher of the GPS traces (learch_torch/tasks/taxi/map_matching.py)
    sigma: 10.0           # m, standard deviation of the GPS noise
    radius: 50.0          # m, how far from a fix a street may be to be a candidate
    beta: 30.0            # m, scale of the difference between driving and straight-line distance of consecutive fixes
    candidates: 8         # at most this many candidate streets per fix, nearest first
    max_gap: 500.0        # m, consecutive fixes farther apart split the trace (a GPS outage); raise it for sparse GPS
  generated:
    seed: ${seed}         # seed of the generated road network and trips
    rows: 9               # intersections per column of the generated grid network
    cols: 9               # intersections per row of the generated grid network
    num_train: 250        # generated training trips
    num_val: 100          # generated validation trips
    num_test: 250         # generated test trips
temperature: 0.5
device: ${device}
learner_defaults:       # learner options this task sets (conf/learner/*.yaml read them; learner.X=... wins)
  novelty: 0.0          # no novelty prior: it lowered MaxEnt's validation log-probability (seeds 3-4, docs/taxi.md)
fit:                    # the fit of task.model=gibbs|iohc: log-weights, Adam steps on the per-decision NLL
  lr: 0.1               # Adam step (repro_taxi.py picks 0.1 on validation in 11 of 15 fits)
  l2: 0.0               # l2/2 |w|^2 on the per-segment weights (features=full)
  init_segment: 0.01    # starting per-segment weight (features=full)
