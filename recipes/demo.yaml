# Run: clipft train recipes/demo.yaml --resume   (part of `clipft demo --task drawer-open`)
# clipft's tiny ViT from scratch on the demo's drawer-open data, not the paper's sampling: frame
# groups of 8 (the paper's loss on every pair inside a group) and tie pairs, 32 moves of the arm
# alone per step from the controller's own moves, whose R1 - R2 is driven to 0 (loss + 100 x
# mean((R1 - R2)^2)), so that the paper's controller is not misled far from the handle. Held-out A
# and the move signal measure are logged in metrics.jsonl (docs/signal.md). One torch thread: the run is then
# bit-reproducible (two runs wrote the same weights), so two demos print the same tables.
output: outputs/demo/run
model:
  architecture: clipft-tiny-p16-112
  pretrained: ""
data:
  datasets:
  - outputs/demo/drawer-open
  validation_fraction: 0.1
  validation_pairs: 1000
  augment_shift: 8
  augment_brightness: 0.1
  group_size: 8
  move_datasets:
  - outputs/demo/moves/drawer-open
  tie_pairs: 32
  tie_weight: 100
  validation_moves:
  - outputs/demo/moves-heldout/drawer-open
steps: 250
pairs_per_step: 32
learning_rate: 0.0005
weight_decay: 0.1
warmup_steps: 25
eval_every: 50
checkpoint_every: 50
seed: 0
threads: 1
