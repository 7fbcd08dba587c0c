# Run: clipft collect datasets/demo.yaml --resume   (part of `clipft demo --task drawer-open`)
# A small drawer-open dataset for the demo pipeline (~1 min here).
task: drawer-open
samples: 3000
output: outputs/demo
threshold: 0.001
image_size: 224
camera: corner4
seed: 1000
episode_steps: 400
