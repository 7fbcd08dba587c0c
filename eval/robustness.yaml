# Run: clipft train recipes/tiny-multitask-wise.yaml && clipft eval eval/robustness.yaml --workers 2 --threads 1
# The robustness table's drawer-open column: the one checkpoint of Tables 4 and 5 (recipes/tiny-multitask-wise.yaml)
# with the paper's controller (no gate, no follow), on clean images and with each kind of perturbation at its middle
# level (docs/eval.md: camera 2 cm and 3 deg, light +-30%, colours 0.3, one 3-cm distractor, sensor noise 5, blur
# 1 px, JPEG 70), beside no signal (it takes no images, so its figure is the clean one); then the same model with
# each trial's view calibrated to the training data's (view_reference: aligned and colour-matched at the trial's
# first image) under the kinds that calibration addresses. Trial k sees the same perturbation in every column of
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
- name: tiny wise, clean
  kind: clip
  model:
    architecture: clipft-tiny-p16-112
    pretrained: local-dir:outputs/runs/tiny-multitask-wise/export
- name: tiny wise, camera middle
  kind: clip
  perturbation: {camera: middle}
  model:
    architecture: clipft-tiny-p16-112
    pretrained: local-dir:outputs/runs/tiny-multitask-wise/export
- name: tiny wise, light middle
  kind: clip
  perturbation: {light: middle}
  model:
    architecture: clipft-tiny-p16-112
    pretrained: local-dir:outputs/runs/tiny-multitask-wise/export
- name: tiny wise, colours middle
  kind: clip
  perturbation: {colours: middle}
  model:
    architecture: clipft-tiny-p16-112
    pretrained: local-dir:outputs/runs/tiny-multitask-wise/export
- name: tiny wise, distractors middle
  kind: clip
  perturbation: {distractors: middle}
  model:
    architecture: clipft-tiny-p16-112
    pretrained: local-dir:outputs/runs/tiny-multitask-wise/export
- name: tiny wise, noise middle
  kind: clip
  perturbation: {noise: middle}
  model:
    architecture: clipft-tiny-p16-112
    pretrained: local-dir:outputs/runs/tiny-multitask-wise/export
- name: tiny wise, blur middle
  kind: clip
  perturbation: {blur: middle}
  model:
    architecture: clipft-tiny-p16-112
    pretrained: local-dir:outputs/runs/tiny-multitask-wise/export
- name: tiny wise, jpeg middle
  kind: clip
  perturbation: {jpeg: middle}
  model:
    architecture: clipft-tiny-p16-112
    pretrained: local-dir:outputs/runs/tiny-multitask-wise/export
- name: tiny wise calibrated, clean
  kind: clip
  view_reference: [outputs/datasets/metaworld-6task-view112/drawer-open]
  model:
    architecture: clipft-tiny-p16-112
    pretrained: local-dir:outputs/runs/tiny-multitask-wise/export
- name: tiny wise calibrated, camera middle
  kind: clip
  perturbation: {camera: middle}
  view_reference: [outputs/datasets/metaworld-6task-view112/drawer-open]
  model:
    architecture: clipft-tiny-p16-112
    pretrained: local-dir:outputs/runs/tiny-multitask-wise/export
- name: tiny wise calibrated, light middle
  kind: clip
  perturbation: {light: middle}
  view_reference: [outputs/datasets/metaworld-6task-view112/drawer-open]
  model:
    architecture: clipft-tiny-p16-112
    pretrained: local-dir:outputs/runs/tiny-multitask-wise/export
- name: tiny wise calibrated, colours middle
  kind: clip
  perturbation: {colours: middle}
  view_reference: [outputs/datasets/metaworld-6task-view112/drawer-open]
  model:
    architecture: clipft-tiny-p16-112
    pretrained: local-dir:outputs/runs/tiny-multitask-wise/export
