# Run: clipft collect datasets/demo-box.yaml [--resume]   (clipft demo's first stage)
# The demo's data: the box twin (the paper's myCobot task, section 5), 4,000 samples as the paper collected and as
# datasets/rearrange.yaml's box half (the same seed, behaviour and rollouts): 30-step rollouts that reverse within
# 3 cm of the goal after one step there. About 1 min on one core.
task: box-rearrangement
samples: 4000
output: outputs/demo-box
threshold: 0.001
image_size: 224
camera: corner4
seed: 1000
episode_steps: 30
behaviour:
  end_tolerance: 0.03
  end_dwell_steps: 1
  phase_step_limit: 40
