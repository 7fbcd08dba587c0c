# Run: clipft collect datasets/rearrange.yaml && clipft collect-moves datasets/rearrange-moves.yaml &&
#      clipft collect-moves datasets/rearrange-moves-heldout.yaml && clipft train recipes/tiny-rearrange-moves.yaml
# recipes/tiny-rearrange.yaml with move pairs (not the paper's): 32 moves a step of the twins' Goal and
# no-signal controllers (consecutive control steps, labelled by the true change of distance) added to the
# paper's per-pair loss, so the signal is trained on moves of the size the controller makes. The twins'
# robot carries its object, so there are no moves of the robot alone to tie (recipes/tiny-multitask.yaml's
# tie pairs).
output: outputs/runs/tiny-rearrange-moves
model:
  architecture: clipft-tiny-p16-160
  pretrained: ""
data:
  datasets:
  - outputs/datasets/rearrange/chair-rearrangement
  - outputs/datasets/rearrange/box-rearrangement
  validation_fraction: 0.1
  validation_pairs: 2000
  group_size: 8
  move_datasets:
  - outputs/datasets/rearrange-moves/chair-rearrangement
  - outputs/datasets/rearrange-moves/box-rearrangement
  move_pairs: 32
  validation_moves:
  - outputs/datasets/rearrange-moves-heldout/chair-rearrangement
  - outputs/datasets/rearrange-moves-heldout/box-rearrangement
steps: 1500
pairs_per_step: 64
learning_rate: 0.0005
weight_decay: 0.1
warmup_steps: 100
eval_every: 250
checkpoint_every: 250
threads: 1
seed: 0
