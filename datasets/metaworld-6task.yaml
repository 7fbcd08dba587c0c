# Run: clipft collect datasets/metaworld-6task.yaml [--resume]
# The paper's multitask data: six MetaWorld tasks, 1e5 images in all (Algorithm 1, section 4.2).
task: all
samples: 16667
output: outputs/datasets/metaworld-6task
threshold: 0.001
image_size: 224
camera: corner4
seed: 1000
episode_steps: 400
