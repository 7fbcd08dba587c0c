# Run: clipft collect datasets/rearrange.yaml [--workers 2] [--resume]
# The simulated twins of the paper's real-robot tasks (section 5): 4,000 samples per robot, as the paper collected;
# 100-step rollouts, so about 50 initial positions per task.
task: chair-rearrangement,box-rearrangement
samples: 4000
output: outputs/datasets/rearrange
threshold: 0.001
image_size: 224
camera: corner4
seed: 1000
episode_steps: 100
workers: 1
