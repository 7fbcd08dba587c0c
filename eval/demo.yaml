# Run: clipft eval eval/demo.yaml --resume   (part of `clipft demo --task drawer-open`)
# The demo's tiny model driving the paper's controller (no gate, no follow) beside the Goal oracle,
# the signal-free controller, the model's signal with a random sign (its size kept) and noise of 1e-4, 10
# drawer-open trials on MT1 seed 0 (held out from every dataset);
# text accuracy A on the held-out frames and the move signal measure on held-out controller moves.
tasks: drawer-open
trials: 10
steps: 0
seed: 0
lockstep: 5
threads: 1
substeps: 8
camera: corner4
image_size: 224
stop_at_success: true
output: outputs/demo/eval
scorers:
- name: Goal
  kind: goal
- name: No signal
  kind: none
- name: tiny (demo), paper's controller
  kind: clip
  model:
    architecture: clipft-tiny-p16-112
    pretrained: local-dir:outputs/demo/run/export
# the ablation that says whether the model's sign steers: its signal with a random sign each step
- name: tiny (demo), random sign
  kind: clip
  random_sign: true
  model:
    architecture: clipft-tiny-p16-112
    pretrained: local-dir:outputs/demo/run/export
# the model-free control: Gaussian noise of a set size in place of a signal
- name: noise 1e-4
  kind: noise
  sigma: 1.0e-4
text_accuracy_datasets:
- outputs/demo/heldout/drawer-open
text_accuracy_pairs: 2000
move_datasets:
- outputs/demo/moves-heldout/drawer-open
