# Run: clipft train recipes/demo.yaml --resume   (part of `clipft demo` / `make demo`; ~5 min here)
# clipft's tiny ViT from scratch on the demo's drawer-open data.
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
steps: 400
pairs_per_step: 64
learning_rate: 0.0005
weight_decay: 0.1
warmup_steps: 40
eval_every: 100
checkpoint_every: 100
seed: 0
threads: 1
