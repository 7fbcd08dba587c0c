# Run: clipft train recipes/tiny-multitask-view.yaml && clipft collect-moves datasets/metaworld-6task-moves.yaml
#      && clipft collect-moves datasets/metaworld-6task-moves-heldout.yaml && clipft train recipes/tiny-multitask-wise.yaml
# The one checkpoint of Tables 4 and 5 (not the paper's recipe): stage 2 of recipes/tiny-multitask-graded.yaml (ties
# and graded move pairs on top of the stage-1 model), whose export is WiSE-FT's mix, 0.75 x the stage-1 weights +
# 0.25 x the fine-tuned ones, with signal_scale 0.02. The graded stage makes the signal right for the paper's
# controller and costs A on random frame pairs (0.70-0.86); the mix keeps 0.91-0.98 of A and a signal of the
# stage's direction, 30 to 50 times the graded model's on moves of the arm alone, which drowns the paper's approach
# term; signal_scale 0.02 shrinks it in the weights (a common offset of the text features), its sign kept
# (docs/results.md, Tables 4-5). 14 min on one core.
output: outputs/runs/tiny-multitask-wise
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
wise_ft: 0.25
signal_scale: 0.02
