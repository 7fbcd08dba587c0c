# Run: clipft eval eval/paper-sim.yaml [--trials=10]   (add scorers, e.g. the tiny fine-tuned model: see eval/README.md)
# The paper's simulation protocol (section 4): six MetaWorld tasks, 100 trials each, 1,000 steps (500 for windows).
tasks: all
trials: 100
steps: 0
seed: 0
lockstep: 10
substeps: 8
camera: corner4
image_size: 224
output: outputs/eval/paper-sim
scorers:
- name: Goal
  kind: goal
