# Run: clipft collect-moves datasets/metaworld-6task-moves.yaml && clipft collect-moves datasets/metaworld-6task-moves-heldout.yaml
#      && clipft train recipes/tiny-multitask-graded.yaml   (after recipes/tiny-multitask-view.yaml)
# Stage 2 (not the paper's): the stage-1 model fine-tuned 300 steps with 32 tie pairs and 32 graded move pairs a
# step from the Goal and no-signal controllers' moves: the tie term drives R1 - R2 to 0 on moves of the arm
# alone and to 0.25 x the true change of -distance (m) on moves that changed it, with weight 16000
# (docs/signal.md). The paper's controller divides R1 - R2 by its move of a few mm: a signal in proportion to
# the change, small where the model cannot tell, is what it needs (docs/results.md, Table 4). 13 min on one core.
output: outputs/runs/tiny-multitask-graded
model:
  architecture: clipft-tiny-p16-112
  pretrained: local-dir:outputs/runs/tiny-multitask-view/export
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
  move_datasets:
  - outputs/datasets/metaworld-6task-moves/drawer-close
  - outputs/datasets/metaworld-6task-moves/drawer-open
  - outputs/datasets/metaworld-6task-moves/door-close
  - outputs/datasets/metaworld-6task-moves/door-open
  - outputs/datasets/metaworld-6task-moves/window-close
  - outputs/datasets/metaworld-6task-moves/window-open
  tie_pairs: 32
  move_pairs: 32
  move_gain: 0.25
  tie_weight: 16000
  validation_moves:
  - outputs/datasets/metaworld-6task-moves-heldout/drawer-close
  - outputs/datasets/metaworld-6task-moves-heldout/drawer-open
  - outputs/datasets/metaworld-6task-moves-heldout/door-close
  - outputs/datasets/metaworld-6task-moves-heldout/door-open
  - outputs/datasets/metaworld-6task-moves-heldout/window-close
  - outputs/datasets/metaworld-6task-moves-heldout/window-open
steps: 300
pairs_per_step: 64
learning_rate: 0.0002
weight_decay: 0.1
warmup_steps: 30
eval_every: 150
checkpoint_every: 150
threads: 1
seed: 0
