# Run: clipft collect datasets/rearrange-heldout.yaml
# Held-out data of the rearrangement twins (another seed, the behaviour of datasets/rearrange.yaml) for text
# accuracy (paper Table 8: 2,000 trials on 2,000 images per task) in eval/rearrange-sim.yaml; about 1 min on one core.
task: chair-rearrangement,box-rearrangement
samples: 2000
output: outputs/datasets/rearrange-heldout
threshold: 0.001
image_size: 224
camera: corner4
seed: 2000
episode_steps: 30
behaviour:
  end_tolerance: 0.03
  end_dwell_steps: 1
  phase_step_limit: 40
