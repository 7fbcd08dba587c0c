# Run: clipft train recipes/tiny-multitask-graded.yaml && clipft eval eval/robustness.yaml
# The robustness table's drawer-open rows: the graded model (Table 4's until 2026-12-25) with the paper's controller (no gate, no
# follow) on clean images and with each kind of perturbation at its middle level (docs/eval.md: camera 2 cm and
# 3 deg, light +-30%, colours 0.3, one 3-cm distractor, sensor noise 5, blur 1 px, JPEG 70), beside no signal
# (it takes no images, so its figure is the clean one). Trial k sees the same perturbation in every column of
# its kind. 100 trials on MT1 seeds 0-1 (training data: 1000 and up); fast path, except the image corruptions'
# columns (noise, blur, JPEG), which take the reference path. --perturbation.KIND LEVEL on the command line
# perturbs the clean column too; a column's own level replaces it.
tasks: drawer-open
trials: 100
steps: 0
seed: 0
lockstep: 10
substeps: 8
camera: corner4
image_size: 224
fast_render: true
stop_at_success: true
output: outputs/eval/robustness
scorers:
- name: No signal
  kind: none
- name: tiny graded, clean
  kind: clip
  model:
    architecture: clipft-tiny-p16-112
    pretrained: local-dir:outputs/runs/tiny-multitask-graded/export
- name: tiny graded, camera middle
  kind: clip
  perturbation: {camera: middle}
  model:
    architecture: clipft-tiny-p16-112
    pretrained: local-dir:outputs/runs/tiny-multitask-graded/export
- name: tiny graded, light middle
  kind: clip
  perturbation: {light: middle}
  model:
    architecture: clipft-tiny-p16-112
    pretrained: local-dir:outputs/runs/tiny-multitask-graded/export
- name: tiny graded, colours middle
  kind: clip
  perturbation: {colours: middle}
  model:
    architecture: clipft-tiny-p16-112
    pretrained: local-dir:outputs/runs/tiny-multitask-graded/export
- name: tiny graded, distractors middle
  kind: clip
  perturbation: {distractors: middle}
  model:
    architecture: clipft-tiny-p16-112
    pretrained: local-dir:outputs/runs/tiny-multitask-graded/export
- name: tiny graded, noise middle
  kind: clip
  perturbation: {noise: middle}
  model:
    architecture: clipft-tiny-p16-112
    pretrained: local-dir:outputs/runs/tiny-multitask-graded/export
- name: tiny graded, blur middle
  kind: clip
  perturbation: {blur: middle}
  model:
    architecture: clipft-tiny-p16-112
    pretrained: local-dir:outputs/runs/tiny-multitask-graded/export
- name: tiny graded, jpeg middle
  kind: clip
  perturbation: {jpeg: middle}
  model:
    architecture: clipft-tiny-p16-112
    pretrained: local-dir:outputs/runs/tiny-multitask-graded/export
