# Run: clipft train recipes/tiny-multitask.yaml && clipft eval eval/tiny-finetune.yaml
# Goal oracle, the signal-free controller and clipft's tiny model fine-tuned by recipes/tiny-multitask.yaml,
# with the paper's controller (no gate, no follow) and with its signal used only within 3 cm of the handle
# (Tables 4 and 5), on the fast path (each model's view rendered at its input size) with trials retired at
# their first success (any-step figures; last-step figures not measured), on both cores.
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
output: outputs/eval/tiny-finetune
scorers:
- name: Goal
  kind: goal
- name: No signal
  kind: none
- name: tiny (finetune), paper's controller
  kind: clip
  model:
    architecture: clipft-tiny-p16-112
    pretrained: local-dir:outputs/runs/tiny-multitask/export
- name: tiny, signal within 3 cm
  kind: clip
  model:
    architecture: clipft-tiny-p16-112
    pretrained: local-dir:outputs/runs/tiny-multitask/export
  signal_radius: 0.03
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
