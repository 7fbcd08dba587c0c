# Run: clipft collect-moves datasets/demo-moves.yaml --resume   (part of `clipft demo --task drawer-open`)
# The randomized controller's own moves on drawer-open (every control step of 2 x 10 trials, MT1
# seed 3000: variations apart from collection, evaluation and the held-out sets), for the tie pairs.
task: drawer-open
trials: 10
steps: 150
seed: 3000
scorers:
- name: Goal
  kind: goal
- name: No signal
  kind: none
output: outputs/demo/moves
