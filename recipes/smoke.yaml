# Run: clipft demo --task drawer-open && clipft train recipes/smoke.yaml   (a few steps of the tiny model on the demo dataset; used by the tests)
output: outputs/runs/smoke
model:
  architecture: clipft-tiny-p16-112
  pretrained: ""
data:
  datasets:
  - outputs/demo/drawer-open
  validation_fraction: 0.34
  validation_pairs: 200
steps: 6
pairs_per_step: 8
learning_rate: 0.0005
warmup_steps: 2
eval_every: 3
checkpoint_every: 3
log_every: 1
seed: 0
