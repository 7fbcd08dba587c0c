# Run: clipft train recipes/tiny-multitask-graded.yaml && clipft eval eval/tiny-graded.yaml
# The signal-free controller and the tiny model of recipes/tiny-multitask-graded.yaml (graded move pairs) with the
# paper's controller (no gate, no follow), then its signal with a random sign (the control), fast path,
# trials retired at their first success (any-step figures), 100 trials a task on MT1 seeds 0-1, with the
# move measure on held-out moves, on both cores.
tasks: all
trials: 100
steps: 0
seed: 0
lockstep: 10
substeps: 8
camera: corner4
image_size: 224
fast_render: true
stop_at_success: true
output: outputs/eval/tiny-graded
scorers:
- name: No signal
  kind: none
- name: tiny graded, paper's controller
  kind: clip
  model:
    architecture: clipft-tiny-p16-112
    pretrained: local-dir:outputs/runs/tiny-multitask-graded/export
# the ablation: the same signal with a random sign each step (its size kept)
- name: tiny graded, paper's controller, random sign
  kind: clip
  random_sign: true
  model:
    architecture: clipft-tiny-p16-112
    pretrained: local-dir:outputs/runs/tiny-multitask-graded/export
move_datasets:
- outputs/datasets/metaworld-6task-moves-heldout/drawer-close
- outputs/datasets/metaworld-6task-moves-heldout/drawer-open
- outputs/datasets/metaworld-6task-moves-heldout/door-close
- outputs/datasets/metaworld-6task-moves-heldout/door-open
- outputs/datasets/metaworld-6task-moves-heldout/window-close
- outputs/datasets/metaworld-6task-moves-heldout/window-open
