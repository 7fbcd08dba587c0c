# Run: clipft collect-moves datasets/metaworld-6task-moves-heldout.yaml --resume
# Held-out controller moves on the six MetaWorld tasks (MT1 seed 4000) for the move signal measure.
task: all
trials: 5
steps: 150
seed: 4000
scorers:
- name: Goal
  kind: goal
- name: No signal
  kind: none
output: outputs/datasets/metaworld-6task-moves-heldout
