# Run: clipft collect datasets/rearrange.yaml && clipft train recipes/tiny-rearrange.yaml && clipft collect datasets/rearrange-randomised.yaml && clipft train recipes/tiny-rearrange-randomised.yaml && clipft eval eval/robustness-twins.yaml
# The robustness table's twin rows: the tiny model of recipes/tiny-rearrange.yaml (both twins) with the paper's
# controller on clean images and with each kind of perturbation at its middle level (docs/eval.md: camera 2 cm
# and 3 deg, light +-30%, colours 0.3, one 3-cm distractor, sensor noise 5, blur 1 px, JPEG 70), beside no
# signal (it takes no images). The paper's protocol of 5 initial positions x 6 trials on the positions of seeds
# 0-4: 150 trials a cell, as Table 7. Trial k sees the same perturbation in every column of its kind. The next
# eight columns are the same for recipes/tiny-rearrange-randomised.yaml's model (trained for it), the last eight
# for the first model with each trial's view calibrated to its training data's (view_reference: aligned and
# colour-matched at the trial's first image).
tasks: chair-rearrangement,box-rearrangement
trials: 150
steps: 0
seed: 0
lockstep: 10
camera: corner4
image_size: 224
output: outputs/eval/robustness-twins
scorers:
- name: No signal
  kind: none
- name: tiny (finetune), clean
  kind: clip
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-rearrange/export
- name: tiny (finetune), camera middle
  kind: clip
  perturbation: {camera: middle}
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-rearrange/export
- name: tiny (finetune), light middle
  kind: clip
  perturbation: {light: middle}
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-rearrange/export
- name: tiny (finetune), colours middle
  kind: clip
  perturbation: {colours: middle}
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-rearrange/export
- name: tiny (finetune), distractors middle
  kind: clip
  perturbation: {distractors: middle}
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-rearrange/export
- name: tiny (finetune), noise middle
  kind: clip
  perturbation: {noise: middle}
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-rearrange/export
- name: tiny (finetune), blur middle
  kind: clip
  perturbation: {blur: middle}
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-rearrange/export
- name: tiny (finetune), jpeg middle
  kind: clip
  perturbation: {jpeg: middle}
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-rearrange/export
# recipes/tiny-rearrange-randomised.yaml's model (trained on the clean data and on perturbed copies of it:
# camera, light, colours and sensor noise at the middle level), the same columns
- name: tiny (randomised), clean
  kind: clip
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-rearrange-randomised/export
- name: tiny (randomised), camera middle
  kind: clip
  perturbation: {camera: middle}
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-rearrange-randomised/export
- name: tiny (randomised), light middle
  kind: clip
  perturbation: {light: middle}
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-rearrange-randomised/export
- name: tiny (randomised), colours middle
  kind: clip
  perturbation: {colours: middle}
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-rearrange-randomised/export
- name: tiny (randomised), distractors middle
  kind: clip
  perturbation: {distractors: middle}
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-rearrange-randomised/export
- name: tiny (randomised), noise middle
  kind: clip
  perturbation: {noise: middle}
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-rearrange-randomised/export
- name: tiny (randomised), blur middle
  kind: clip
  perturbation: {blur: middle}
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-rearrange-randomised/export
- name: tiny (randomised), jpeg middle
  kind: clip
  perturbation: {jpeg: middle}
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-rearrange-randomised/export
- name: tiny (finetune) calibrated, clean
  kind: clip
  view_reference: [outputs/datasets/rearrange/chair-rearrangement, outputs/datasets/rearrange/box-rearrangement]
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-rearrange/export
- name: tiny (finetune) calibrated, camera middle
  kind: clip
  perturbation: {camera: middle}
  view_reference: [outputs/datasets/rearrange/chair-rearrangement, outputs/datasets/rearrange/box-rearrangement]
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-rearrange/export
- name: tiny (finetune) calibrated, light middle
  kind: clip
  perturbation: {light: middle}
  view_reference: [outputs/datasets/rearrange/chair-rearrangement, outputs/datasets/rearrange/box-rearrangement]
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-rearrange/export
- name: tiny (finetune) calibrated, colours middle
  kind: clip
  perturbation: {colours: middle}
  view_reference: [outputs/datasets/rearrange/chair-rearrangement, outputs/datasets/rearrange/box-rearrangement]
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-rearrange/export
- name: tiny (finetune) calibrated, distractors middle
  kind: clip
  perturbation: {distractors: middle}
  view_reference: [outputs/datasets/rearrange/chair-rearrangement, outputs/datasets/rearrange/box-rearrangement]
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-rearrange/export
- name: tiny (finetune) calibrated, noise middle
  kind: clip
  perturbation: {noise: middle}
  view_reference: [outputs/datasets/rearrange/chair-rearrangement, outputs/datasets/rearrange/box-rearrangement]
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-rearrange/export
- name: tiny (finetune) calibrated, blur middle
  kind: clip
  perturbation: {blur: middle}
  view_reference: [outputs/datasets/rearrange/chair-rearrangement, outputs/datasets/rearrange/box-rearrangement]
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-rearrange/export
- name: tiny (finetune) calibrated, jpeg middle
  kind: clip
  perturbation: {jpeg: middle}
  view_reference: [outputs/datasets/rearrange/chair-rearrangement, outputs/datasets/rearrange/box-rearrangement]
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-rearrange/export
text_accuracy_datasets:
- outputs/datasets/rearrange-heldout/chair-rearrangement
- outputs/datasets/rearrange-heldout/box-rearrangement
text_accuracy_pairs: 2000
