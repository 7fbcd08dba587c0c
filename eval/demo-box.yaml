# Run: clipft demo (its last stage: clipft eval eval/demo-box.yaml --resume)
# The demo's evaluation on the box twin: the paper's protocol of 5 initial positions x 6 trials on the positions
# of seeds 0-4 (150 trials, 50 steps of 1.0 s, the box's gain c = 0.02), the demo model with the paper's
# controller beside the Goal oracle, the signal-free controller, the same model's signal with a random sign each
# step (its size kept) and Gaussian noise in place of the signal: the model's lead over its random sign is what
# its sign is worth. Held-out A on 400 samples of seed 2000 (2,000 pairs). About 2 min on one core.
tasks: box-rearrangement
trials: 150
steps: 0
seed: 0
lockstep: 10
threads: 1
camera: corner4
image_size: 224
output: outputs/demo-box/eval
scorers:
- name: Goal
  kind: goal
- name: No signal
  kind: none
- name: tiny (demo), paper's controller
  kind: clip
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/demo-box/run/export
- name: tiny (demo), random sign
  kind: clip
  random_sign: true
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/demo-box/run/export
- name: noise 1e-3
  kind: noise
  sigma: 1.0e-3
text_accuracy_datasets:
- outputs/demo-box/heldout/box-rearrangement
text_accuracy_pairs: 2000
