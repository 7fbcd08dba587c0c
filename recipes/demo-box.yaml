# Run: clipft collect datasets/demo-box.yaml && clipft train recipes/demo-box.yaml   (clipft demo's third stage)
# The demo's model: clipft's tiny ViT (16-px patches at 160 px) from scratch on the box twin's 4,000 samples, as
# recipes/tiny-rearrange.yaml but on the box alone and for 400 steps (frame groups of 8, 448 pairs a step). One
# torch thread, so two demos on one machine train the same weights. About 8-10 min on one core.
output: outputs/demo-box/run
model:
  architecture: clipft-tiny-p16-160
  pretrained: ""
data:
  datasets:
  - outputs/demo-box/box-rearrangement
  validation_fraction: 0.1
  validation_pairs: 1000
  group_size: 8
steps: 400
pairs_per_step: 64
learning_rate: 0.0005
weight_decay: 0.1
warmup_steps: 40
eval_every: 100
checkpoint_every: 100
threads: 1
seed: 0
