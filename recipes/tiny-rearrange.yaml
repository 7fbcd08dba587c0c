# Run: clipft collect datasets/rearrange.yaml && clipft train recipes/tiny-rearrange.yaml
# clipft's ~8M-parameter ViT from scratch on the two rearrangement twins (4,000 samples each), one model for both
# robots as in the paper (section 5); sized for a 2-core CPU.
output: outputs/runs/tiny-rearrange
model:
  architecture: clipft-tiny-p16-112
  pretrained: ""
data:
  datasets:
  - outputs/datasets/rearrange/chair-rearrangement
  - outputs/datasets/rearrange/box-rearrangement
  validation_fraction: 0.1
  validation_pairs: 2000
steps: 1000
pairs_per_step: 64
learning_rate: 0.0005
weight_decay: 0.1
warmup_steps: 100
eval_every: 250
checkpoint_every: 250
threads: 1
seed: 0
