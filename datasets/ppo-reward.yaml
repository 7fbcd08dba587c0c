# Run: clipft collect datasets/ppo-reward.yaml --resume   (~3 min here)
# The data of the reward model for PPO on door-open and window-open (docs/score.md): the demo's
# collection, on these two tasks. Held out: --seed=2000 --samples=400 --output=outputs/ppo-reward/heldout.
task: door-open,window-open
samples: 3000
output: outputs/ppo-reward
threshold: 0.001
image_size: 224
camera: corner4
seed: 1000
episode_steps: 400
