# Handwritten word recognition (learch_torch/tasks/ocr, thesis 7.4.1; docs/ocr.md): a linear chain model over
# the letters of a word (Viterbi inference) fitted by the task with the subgradient methods of chapter 7
# (task.fit; trainer.iterations passes), or with learned unary functions by functional gradient (task.model=functional).
# The learner and regressor configs are unused.
_target_: learch_torch.tasks.ocr.OcrTask
data:
  root: null              # a letter.data file (Taskar's layout, learch-make-data ocr); null: generate (data.generated)
  generated:
    seed: ${seed}         # seed of the word draw and of the writing
    words: 1000           # generated words (distinct English words of 3-12 letters, 10 folds)
    vocabulary: 20000     # drawn from this many most frequent such words (wordfreq)
    distortion: 1.5       # scale of the elastic distortion of the letters (0: none)
fold: 0                   # the fold 0-9 the splits centre on
train_on: fold            # fold: train on task.fold, test on the others (thesis: 600 / 5,500) | rest: the reverse
val_fold: 1               # validation fold, taken out of the larger side (not task.fold); null: no validation
fit:                      # how the chain model is fitted
  risk: structured        # structured (margin scaled by the Hamming loss, Eq. 7.4) | perceptron | unstructured (unit margin) | independent (per-letter hinge)
  method: incremental     # incremental (a step per word, alpha per pass; 7.4.1) | online (alpha per word) | batch (one step per pass)
  schedule: sqrt          # step size rule: sqrt alpha0/sqrt(t) | constant | linear alpha0/t | inverse_lambda 1/(lambda t)
  alpha0: 0.5             # alpha0 of the rule (0.5 with sqrt: the thesis's 1/(2 sqrt(t)))
  l2: null                # lambda of Eq. 7.4; null: 1/(200 N), N training words (7.4.1)
model: linear            # linear (the linear chain model, task.fit) | functional (unary scores a learned function of [pixels, label], fitted by functional gradient: task.functional)
functional:               # task.model=functional: one regressor per iteration fitted to the risk's impulses (task.fit.risk; task.fit.l2 is lambda of T)
  link: linear            # linear (additive: u = f) | exp (exponentiated: u = exp(f))
  schedule: sqrt          # step size rule of f and T: sqrt alpha0/sqrt(t) | constant | linear alpha0/t
  alpha0: 2.0             # alpha0 of the rule (2: chosen on validation data seed 2, docs/results/ocr.md)
  regressor: mlp_ensemble # mlp_ensemble | tree (learch_torch/core/regressors.py)
  members: 8              # MLP ensemble size
  hidden: 15              # hidden sigmoid units per member
  steps: 150              # Adam steps per fit
  lr: 0.03                # Adam learning rate
  leaves: 10              # leaves per regression tree (regressor=tree)
device: ${device}         # torch device of the features and the model
trainer_defaults:         # trainer options this task sets (conf/trainer/default.yaml reads them; trainer.X=... wins)
  monitor: val/hamming    # best.pt: the lowest validation Hamming error (letter error)
  mode: min               # lower is better
