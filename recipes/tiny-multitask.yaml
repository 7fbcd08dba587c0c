# Run: clipft collect datasets/metaworld-6task.yaml && clipft collect-moves datasets/metaworld-6task-moves.yaml
#      && clipft collect-moves datasets/metaworld-6task-moves-heldout.yaml && clipft train recipes/tiny-multitask.yaml
# clipft's ~8M-parameter ViT from scratch on the six MetaWorld tasks; sized for a 2-core CPU (2,000 steps on
# one thread; the run's time is in docs/results.md, Table 5).
# The 224-px corner4 images are cropped to the region that holds every task's handle, then resized to 112 px.
# Frame groups (not the paper's sampling): each step's 128 frames are 16 groups of 8 frames of one task, and the
# paper's per-pair loss is taken on all 28 pairs inside each group (448 pairs a step for the same encoder work).
# Tie pairs (not the paper's): 32 moves of the arm alone per step, from the controller's own moves on each task,
# whose R1 - R2 is driven to 0 (loss + 100 x mean((R1 - R2)^2)), so that the paper's controller, which divides
# R1 - R2 by a move of a few mm, is not misled far from the handle (docs/signal.md).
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
  move_datasets:
  - outputs/datasets/metaworld-6task-moves/drawer-close
  - outputs/datasets/metaworld-6task-moves/drawer-open
  - outputs/datasets/metaworld-6task-moves/door-close
  - outputs/datasets/metaworld-6task-moves/door-open
  - outputs/datasets/metaworld-6task-moves/window-close
  - outputs/datasets/metaworld-6task-moves/window-open
  tie_pairs: 32
  tie_weight: 100
  validation_moves:
  - outputs/datasets/metaworld-6task-moves-heldout/drawer-close
  - outputs/datasets/metaworld-6task-moves-heldout/drawer-open
  - outputs/datasets/metaworld-6task-moves-heldout/door-close
  - outputs/datasets/metaworld-6task-moves-heldout/door-open
  - outputs/datasets/metaworld-6task-moves-heldout/window-close
  - outputs/datasets/metaworld-6task-moves-heldout/window-open
steps: 2000
pairs_per_step: 64
learning_rate: 0.0005
weight_decay: 0.1
warmup_steps: 100
eval_every: 250
checkpoint_every: 250
threads: 1
seed: 0
