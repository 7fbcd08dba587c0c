# Run: clipft collect datasets/rearrange.yaml && clipft collect datasets/rearrange-away.yaml &&
#      clipft collect-moves datasets/rearrange-moves.yaml && clipft collect-moves datasets/rearrange-moves-heldout.yaml &&
#      clipft train recipes/tiny-chair-away.yaml
# recipes/tiny-chair-moves.yaml with 500 samples of the chair leaving the camera's view added to the chair's
# 4,000 (datasets/rearrange-away.yaml; not the paper's data): at the view's edge the chair-only model reads
# the chair vanishing as the chair under the table and drives it out. The frames whose chair has left the
# view all get the lowest label (data.out_of_view_label, with pair_margin 1 mm so their ties are left out):
# chair-less images that look alike are no longer ranked by a distance they do not show. The chair's model
# for both controllers (docs/results.md, "Rearrangement twins"). 70 minutes on one core beside other jobs.
output: outputs/runs/tiny-chair-away
model:
  architecture: clipft-tiny-p16-160
  pretrained: ""
data:
  datasets:
  - outputs/datasets/rearrange/chair-rearrangement
  - outputs/datasets/rearrange-away/chair-rearrangement
  validation_fraction: 0.1
  validation_pairs: 2000
  group_size: 8
  pair_margin: 0.001
  out_of_view_label: true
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
