# Run: clipft collect datasets/metaworld-6task.yaml --view_size 112 --view_crop '[56,28,224,196]' --output outputs/datasets/metaworld-6task-view112 && clipft train recipes/tiny-multitask-view.yaml
# Stage 1 of recipes/tiny-multitask-graded.yaml: clipft's ~8M-parameter ViT from scratch on the six MetaWorld
# tasks, on the model's view of the paper's 1e5 rollouts (the crop that holds every task's handle, rendered at
# 112 px: the eval's fast path), 1,500 steps of frame groups of 8 and no move data (25 min on one core).
output: outputs/runs/tiny-multitask-view
model:
  architecture: clipft-tiny-p16-112
  pretrained: ""
  image_crop: [56, 28, 224, 196]
data:
  datasets:
  - outputs/datasets/metaworld-6task-view112/drawer-close
  - outputs/datasets/metaworld-6task-view112/drawer-open
  - outputs/datasets/metaworld-6task-view112/door-close
  - outputs/datasets/metaworld-6task-view112/door-open
  - outputs/datasets/metaworld-6task-view112/window-close
  - outputs/datasets/metaworld-6task-view112/window-open
  validation_fraction: 0.1
  validation_pairs: 2000
  group_size: 8
steps: 1500
pairs_per_step: 64
learning_rate: 0.0005
weight_decay: 0.1
warmup_steps: 100
eval_every: 250
checkpoint_every: 250
threads: 1
seed: 0
