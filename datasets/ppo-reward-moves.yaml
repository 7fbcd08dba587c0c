# Run: clipft collect-moves datasets/ppo-reward-moves.yaml --resume
# The randomized controller's own moves on door-open and window-open (2 x 10 trials a task, MT1
# seed 3000), for the tie pairs of recipes/ppo-reward.yaml. Held out: --seed=4000 --trials=5
# --output=outputs/ppo-reward/moves-heldout.
task: door-open,window-open
trials: 10
steps: 150
seed: 3000
scorers:
- name: Goal
  kind: goal
- name: No signal
  kind: none
output: outputs/ppo-reward/moves
