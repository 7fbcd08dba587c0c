# Run: clipft train recipes/tiny-multitask-wise.yaml && clipft eval eval/tiny-wise.yaml --workers 2 --threads 1
# Tables 4 and 5 of one checkpoint: recipes/tiny-multitask-wise.yaml's export (WiSE-FT, 0.75 x stage 1 + 0.25 x
# the graded stage, its signal scaled by 0.02 in the weights) with the paper's controller, its signal with a
# random sign each step (its size kept), no signal and Gaussian noise of 1e-4 in its place: 100 trials a task on
# MT1 seeds 0-1 (the trials of eval/tiny-graded.yaml), with its held-out A. Fast path, trials retired at their
# first success.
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
output: outputs/eval/tiny-wise
scorers:
- name: No signal
  kind: none
- name: noise 1e-4
  kind: noise
  sigma: 0.0001
- name: tiny wise, paper's controller
  kind: clip
  model:
    architecture: clipft-tiny-p16-112
    pretrained: local-dir:outputs/runs/tiny-multitask-wise/export
- name: tiny wise, random sign
  kind: clip
  random_sign: true
  model:
    architecture: clipft-tiny-p16-112
    pretrained: local-dir:outputs/runs/tiny-multitask-wise/export
text_accuracy_datasets:
- outputs/datasets/metaworld-6task-heldout/drawer-close
- outputs/datasets/metaworld-6task-heldout/drawer-open
- outputs/datasets/metaworld-6task-heldout/door-close
- outputs/datasets/metaworld-6task-heldout/door-open
- outputs/datasets/metaworld-6task-heldout/window-close
- outputs/datasets/metaworld-6task-heldout/window-open
text_accuracy_pairs: 2000
