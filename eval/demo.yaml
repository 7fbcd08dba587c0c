# Run: clipft eval eval/demo.yaml --resume   (part of `clipft demo` / `make demo`; ~3 min here)
# The demo's tiny model beside the Goal oracle and the signal-free controller, 5 drawer-open trials.
tasks: drawer-open
trials: 5
steps: 0
seed: 0
lockstep: 5
threads: 1
substeps: 8
camera: corner4
image_size: 224
output: outputs/demo/eval
scorers:
- name: Goal
  kind: goal
- name: No signal
  kind: none
- name: tiny (demo)
  kind: clip
  model:
    architecture: clipft-tiny-p16-112
    pretrained: local-dir:outputs/demo/run/export
text_accuracy_datasets:
- outputs/demo/heldout/drawer-open
text_accuracy_pairs: 2000
