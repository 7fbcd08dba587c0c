# Run: clipft collect datasets/metaworld-6task.yaml --workers 2 && clipft train recipes/tiny-multitask.yaml
# clipft's ~8M-parameter ViT from scratch on the six MetaWorld tasks; sized for a 2-core CPU (under an hour:
# 4,000 steps on one thread took 51 min with the frames' decoding, beside other jobs, on 2026-12-14).
output: outputs/runs/tiny-multitask
model:
  architecture: clipft-tiny-p16-112
  pretrained: ""
data:
  datasets:
  - outputs/datasets/metaworld-6task/drawer-close
  - outputs/datasets/metaworld-6task/drawer-open
  - outputs/datasets/metaworld-6task/door-close
  - outputs/datasets/metaworld-6task/door-open
  - outputs/datasets/metaworld-6task/window-close
  - outputs/datasets/metaworld-6task/window-open
  validation_fraction: 0.1
  validation_pairs: 2000
steps: 4000
pairs_per_step: 64
learning_rate: 0.0005
weight_decay: 0.1
warmup_steps: 100
eval_every: 250
checkpoint_every: 250
threads: 1
seed: 0
