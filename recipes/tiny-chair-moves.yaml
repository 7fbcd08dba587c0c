# Run: clipft collect datasets/rearrange.yaml && clipft collect-moves datasets/rearrange-moves.yaml &&
#      clipft collect-moves datasets/rearrange-moves-heldout.yaml && clipft train recipes/tiny-chair-moves.yaml
# recipes/tiny-rearrange-moves.yaml for the chair twin alone (not the paper's): the same model, steps and
# 32 move pairs a step, on the chair's 4,000 samples and its controller moves only. With the paper's
# controller it moves the chair under the table in 0.82 of 150 trials, against 0.75 for the model shared
# with the box (docs/results.md, "Rearrangement twins"). 70 minutes on one core beside another training.
output: outputs/runs/tiny-chair-moves
model:
  architecture: clipft-tiny-p16-160
  pretrained: ""
data:
  datasets:
  - outputs/datasets/rearrange/chair-rearrangement
  validation_fraction: 0.1
  validation_pairs: 2000
  group_size: 8
  move_datasets:
  - outputs/datasets/rearrange-moves/chair-rearrangement
  move_pairs: 32
  validation_moves:
  - outputs/datasets/rearrange-moves-heldout/chair-rearrangement
steps: 1500
pairs_per_step: 64
learning_rate: 0.0005
weight_decay: 0.1
warmup_steps: 100
eval_every: 250
checkpoint_every: 250
threads: 1
seed: 0