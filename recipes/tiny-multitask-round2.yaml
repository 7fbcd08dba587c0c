# Run: clipft collect-moves datasets/metaworld-6task-moves-model.yaml && clipft train recipes/tiny-multitask-round2.yaml
# Round 2 (not the paper's): recipes/tiny-multitask.yaml's model fine-tuned for 200 steps on the moves of the
# paper's controller driven by that model (datasets/metaworld-6task-moves-model.yaml) beside the Goal and
# no-signal moves: their arm-alone moves as tie pairs, and 32 moves a step that changed the distance added to
# the paper's per-pair loss (data.move_pairs), so the signal is trained on the moves the model's own controller
# makes (docs/signal.md, "Training in rounds").
output: outputs/runs/tiny-multitask-round2
model:
  architecture: clipft-tiny-p16-112
  pretrained: local-dir:outputs/runs/tiny-multitask/export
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
  - outputs/datasets/metaworld-6task-moves-model/drawer-close
  - outputs/datasets/metaworld-6task-moves-model/drawer-open
  - outputs/datasets/metaworld-6task-moves-model/door-close
  - outputs/datasets/metaworld-6task-moves-model/door-open
  - outputs/datasets/metaworld-6task-moves-model/window-close
  - outputs/datasets/metaworld-6task-moves-model/window-open
  tie_pairs: 32
  move_pairs: 32
  tie_weight: 100
  validation_moves:
  - outputs/datasets/metaworld-6task-moves-heldout/drawer-close
  - outputs/datasets/metaworld-6task-moves-heldout/drawer-open
  - outputs/datasets/metaworld-6task-moves-heldout/door-close
  - outputs/datasets/metaworld-6task-moves-heldout/door-open
  - outputs/datasets/metaworld-6task-moves-heldout/window-close
  - outputs/datasets/metaworld-6task-moves-heldout/window-open
steps: 200
pairs_per_step: 64
learning_rate: 0.0002
weight_decay: 0.1
warmup_steps: 20
eval_every: 100
checkpoint_every: 100
threads: 1
seed: 0
