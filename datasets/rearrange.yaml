# Run: clipft collect datasets/rearrange.yaml [--resume]
# The simulated twins of the paper's real-robot tasks (section 5): 4,000 samples per robot, as the paper collected.
# 30-step rollouts (about 150 initial positions per task) whose behaviour reverses within 3 cm of the goal
# after one step there: with the MetaWorld defaults (1 cm, 5 steps) the noisy box dwelt at its goal and a
# quarter of its frames lay within 9 mm of it, pairs of near-equal distance that teach nothing.
task: chair-rearrangement,box-rearrangement
samples: 4000
output: outputs/datasets/rearrange
threshold: 0.001
image_size: 224
camera: corner4
seed: 1000
episode_steps: 30
behaviour:
  end_tolerance: 0.03
  end_dwell_steps: 1
  phase_step_limit: 40
