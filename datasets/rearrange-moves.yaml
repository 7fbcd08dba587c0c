# Run: clipft collect-moves datasets/rearrange-moves.yaml --resume
# The randomized controller's own moves on the rearrangement twins: every control step of one protocol set
# (seed 3000's 5 initial positions x 6 trials: apart from collection 1000 up, held-out 2000 and evaluation
# 0 up) for the Goal and no-signal columns with each twin's gains, for the move pairs of
# recipes/tiny-rearrange-moves.yaml.
task: chair-rearrangement,box-rearrangement
trials: 30
steps: 0
seed: 3000
scorers:
- name: Goal
  kind: goal
- name: No signal
  kind: none
output: outputs/datasets/rearrange-moves
