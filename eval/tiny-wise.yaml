# Run: clipft train recipes/tiny-multitask-wise.yaml && clipft eval eval/tiny-wise.yaml --controller.signal_gain 0.02 --output outputs/eval/tiny-wise-gain
# Tables 4 and 5 of one checkpoint: recipes/tiny-multitask-wise.yaml's export (WiSE-FT, 0.75 x stage 1 + 0.25 x
# the graded stage) and its signal with a random sign each step (its size kept), 100 trials a task on MT1 seeds
# 0-1, with its held-out A. Plain: the paper's controller. With --controller.signal_gain 0.02 (clipft's, not the
# paper's: the signal scaled down to the graded model's size, beside the approach term) both columns get the
# same gain, so the random sign stays the size-matched control. Fast path, trials retired at their first success.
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
- name: wise 0.25
  kind: clip
  model:
    architecture: clipft-tiny-p16-112
    pretrained: local-dir:outputs/runs/tiny-multitask-wise/export
- name: wise 0.25, random sign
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
