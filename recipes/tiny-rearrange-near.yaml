# Run: clipft train recipes/tiny-rearrange.yaml && clipft train recipes/tiny-rearrange-near.yaml
# Second stage for the rearrangement twins (not the paper's): continue from recipes/tiny-rearrange.yaml's export
# with half of the pairs drawn as two frames at most 2 samples apart in one episode, the small one-move
# differences the controller scores in closed loop.
output: outputs/runs/tiny-rearrange-near
model:
  architecture: clipft-tiny-p16-112
  pretrained: local-dir:outputs/runs/tiny-rearrange/export
data:
  datasets:
  - outputs/datasets/rearrange/chair-rearrangement
  - outputs/datasets/rearrange/box-rearrangement
  validation_fraction: 0.1
  validation_pairs: 2000
  near_pairs: 0.5
  near_window: 2
steps: 500
pairs_per_step: 64
learning_rate: 0.0002
weight_decay: 0.1
warmup_steps: 50
eval_every: 250
checkpoint_every: 250
threads: 1
seed: 0
