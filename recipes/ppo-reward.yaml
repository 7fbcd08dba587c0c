# Run: clipft train recipes/ppo-reward.yaml --resume   (~6 min here, after datasets/ppo-reward*.yaml)
# The reward model for PPO on door-open and window-open (docs/score.md): the demo's recipe on both
# tasks, twice its steps. One torch thread: the run is bit-reproducible.
output: outputs/ppo-reward/run
model:
  architecture: clipft-tiny-p16-112
  pretrained: ""
data:
  datasets:
  - outputs/ppo-reward/door-open
  - outputs/ppo-reward/window-open
  validation_fraction: 0.1
  validation_pairs: 1000
  augment_shift: 8
  augment_brightness: 0.1
  group_size: 8
  move_datasets:
  - outputs/ppo-reward/moves/door-open
  - outputs/ppo-reward/moves/window-open
  tie_pairs: 32
  tie_weight: 100
  validation_moves:
  - outputs/ppo-reward/moves-heldout/door-open
  - outputs/ppo-reward/moves-heldout/window-open
steps: 500
pairs_per_step: 32
learning_rate: 0.0005
weight_decay: 0.1
warmup_steps: 25
eval_every: 100
checkpoint_every: 100
seed: 0
threads: 1
