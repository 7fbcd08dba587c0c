# Run: clipft collect datasets/metaworld-6task.yaml --workers 2 && clipft train recipes/tiny-multitask.yaml
# clipft's ~8M-parameter ViT from scratch on the six MetaWorld tasks; sized for a 2-core CPU (4,000 steps on
# one thread: 51 min with the frames' decoding on 2026-12-14, 67 min on 2026-12-15 beside two other jobs;
# frame groups cost the same per step: 1.45 vs 1.37 steps/s in one `clipft bench train` run).
# The 224-px corner4 images are cropped to the region that holds every task's handle, then resized to 112 px.
# Frame groups (not the paper's sampling): each step's 128 frames are 16 groups of 8 frames of one task, and the
# paper's per-pair loss is taken on all 28 pairs inside each group (448 pairs a step for the same encoder work).
output: outputs/runs/tiny-multitask
model:
  architecture: clipft-tiny-p16-112
  pretrained: ""
  image_crop: [56, 28, 224, 196]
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
  group_size: 8
steps: 4000
pairs_per_step: 64
learning_rate: 0.0005
weight_decay: 0.1
warmup_steps: 100
eval_every: 250
checkpoint_every: 250
threads: 1
seed: 0
