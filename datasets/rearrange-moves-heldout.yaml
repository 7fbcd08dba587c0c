# Run: clipft collect-moves datasets/rearrange-moves-heldout.yaml --resume
# Held-out controller moves on the rearrangement twins (one trial from each of seed 4000's 5 initial positions)
# for the move signal measure in recipes/tiny-rearrange-moves.yaml's validation.
task: chair-rearrangement,box-rearrangement
trials: 5
steps: 0
seed: 4000
scorers:
- name: Goal
  kind: goal
- name: No signal
  kind: none
output: outputs/datasets/rearrange-moves-heldout
