# Run: clipft train recipes/tiny-multitask-graded.yaml && clipft eval eval/tiny-graded.yaml
# The signal-free controller and the tiny model of recipes/tiny-multitask-graded.yaml (graded move pairs) with the
# paper's controller (no gate, no follow), then its signal with a random sign and Gaussian noise of 1e-4 (the
# controls of a signal's size), fast path, trials retired at their first success (any-step figures), 100 trials
# a task on MT1 seeds 0-1, with the same checkpoint's text accuracy A on the held-out sets (Table 5:
# clipft collect datasets/metaworld-6task-heldout.yaml) and the move measure on held-out moves, on both cores.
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
# the model-free control of the same kind: noise of a size that beats no signal on drawer-open
- name: noise 1e-4
  kind: noise
  sigma: 1.0e-4
text_accuracy_datasets:
- outputs/datasets/metaworld-6task-heldout/drawer-close
- outputs/datasets/metaworld-6task-heldout/drawer-open
- outputs/datasets/metaworld-6task-heldout/door-close
- outputs/datasets/metaworld-6task-heldout/door-open
- outputs/datasets/metaworld-6task-heldout/window-close
- outputs/datasets/metaworld-6task-heldout/window-open
text_accuracy_pairs: 2000
move_datasets:
- outputs/datasets/metaworld-6task-moves-heldout/drawer-close
- outputs/datasets/metaworld-6task-moves-heldout/drawer-open
- outputs/datasets/metaworld-6task-moves-heldout/door-close
- outputs/datasets/metaworld-6task-moves-heldout/door-open
- outputs/datasets/metaworld-6task-moves-heldout/window-close
- outputs/datasets/metaworld-6task-moves-heldout/window-open
