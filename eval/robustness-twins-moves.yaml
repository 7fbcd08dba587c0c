# Run: clipft collect datasets/rearrange.yaml && clipft collect-moves datasets/rearrange-moves.yaml && clipft collect-moves datasets/rearrange-moves-heldout.yaml && clipft train recipes/tiny-rearrange-moves.yaml && clipft eval eval/robustness-twins-moves.yaml
# The robustness table's best twin model: recipes/tiny-rearrange-moves.yaml (move pairs) on clean images as it
# is, then with every image smoothed (smooth: 1 px of its input) and each trial's view calibrated to its
# training data's (view_reference: aligned, colour-matched and evened out at the trial's first image), on
# clean images and under each kind of perturbation at its middle level (docs/eval.md). The paper's protocol
# of 5 initial positions x 6 trials on the positions of seeds 0-4: 150 trials a cell; trial k sees the same
# perturbation as in eval/robustness-twins.yaml. No signal is that suite's column.
tasks: chair-rearrangement,box-rearrangement
trials: 150
steps: 0
seed: 0
lockstep: 10
camera: corner4
image_size: 224
output: outputs/eval/robustness-twins-moves
scorers:
- name: tiny (moves), clean
  kind: clip
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-rearrange-moves/export
- name: tiny (moves) smoothed, calibrated, clean
  kind: clip
  smooth: 1.0
  view_reference: [outputs/datasets/rearrange/chair-rearrangement, outputs/datasets/rearrange/box-rearrangement]
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-rearrange-moves/export
- name: tiny (moves) smoothed, calibrated, camera middle
  kind: clip
  perturbation: {camera: middle}
  smooth: 1.0
  view_reference: [outputs/datasets/rearrange/chair-rearrangement, outputs/datasets/rearrange/box-rearrangement]
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-rearrange-moves/export
- name: tiny (moves) smoothed, calibrated, light middle
  kind: clip
  perturbation: {light: middle}
  smooth: 1.0
  view_reference: [outputs/datasets/rearrange/chair-rearrangement, outputs/datasets/rearrange/box-rearrangement]
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-rearrange-moves/export
- name: tiny (moves) smoothed, calibrated, colours middle
  kind: clip
  perturbation: {colours: middle}
  smooth: 1.0
  view_reference: [outputs/datasets/rearrange/chair-rearrangement, outputs/datasets/rearrange/box-rearrangement]
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-rearrange-moves/export
- name: tiny (moves) smoothed, calibrated, distractors middle
  kind: clip
  perturbation: {distractors: middle}
  smooth: 1.0
  view_reference: [outputs/datasets/rearrange/chair-rearrangement, outputs/datasets/rearrange/box-rearrangement]
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-rearrange-moves/export
- name: tiny (moves) smoothed, calibrated, noise middle
  kind: clip
  perturbation: {noise: middle}
  smooth: 1.0
  view_reference: [outputs/datasets/rearrange/chair-rearrangement, outputs/datasets/rearrange/box-rearrangement]
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-rearrange-moves/export
- name: tiny (moves) smoothed, calibrated, blur middle
  kind: clip
  perturbation: {blur: middle}
  smooth: 1.0
  view_reference: [outputs/datasets/rearrange/chair-rearrangement, outputs/datasets/rearrange/box-rearrangement]
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-rearrange-moves/export
- name: tiny (moves) smoothed, calibrated, jpeg middle
  kind: clip
  perturbation: {jpeg: middle}
  smooth: 1.0
  view_reference: [outputs/datasets/rearrange/chair-rearrangement, outputs/datasets/rearrange/box-rearrangement]
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-rearrange-moves/export
