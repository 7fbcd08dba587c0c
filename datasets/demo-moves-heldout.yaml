# Run: clipft collect-moves datasets/demo-moves-heldout.yaml --resume   (part of `clipft demo --task drawer-open`)
# Held-out controller moves on drawer-open (MT1 seed 4000) for the move signal measure.
task: drawer-open
trials: 5
steps: 150
seed: 4000
scorers:
- name: Goal
  kind: goal
- name: No signal
  kind: none
output: outputs/demo/moves-heldout
