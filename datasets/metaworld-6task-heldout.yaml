# Run: clipft collect datasets/metaworld-6task-heldout.yaml [--resume]
# Held-out data of the six MetaWorld tasks for text accuracy A (paper Table 5: 2,000 trials on 2,000 images per task):
# another seed than datasets/metaworld-6task.yaml, so other variations (10-32 episodes per task), 5 min on one core.
# Its first 400 samples per task are the held-out sets measured before 2026-12-15's third sitting (--samples=400).
task: all
samples: 2000
output: outputs/datasets/metaworld-6task-heldout
threshold: 0.001
image_size: 224
camera: corner4
seed: 2000
episode_steps: 400
