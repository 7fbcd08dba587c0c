# Run: clipft collect-moves datasets/metaworld-6task-moves.yaml --resume
# The randomized controller's own moves on the six MetaWorld tasks (every control step of 2 x 10
# trials per task, MT1 seed 3000: variations apart from collection, evaluation and held-out sets),
# for the tie pairs of recipes/tiny-multitask.yaml.
task: all
trials: 10
steps: 150
seed: 3000
scorers:
- name: Goal
  kind: goal
- name: No signal
  kind: none
output: outputs/datasets/metaworld-6task-moves
