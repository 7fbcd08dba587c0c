# Run: clipft collect-moves datasets/metaworld-6task-moves-model.yaml --resume   (after recipes/tiny-multitask.yaml)
# Round 2's data: the moves of the paper's controller driven by the six-task model itself (10 trials x 150
# steps a task, MT1 seed 3000, as datasets/metaworld-6task-moves.yaml), for recipes/tiny-multitask-round2.yaml.
task: all
trials: 10
steps: 150
seed: 3000
scorers:
- name: tiny (finetune), paper's controller
  kind: clip
  model:
    architecture: clipft-tiny-p16-112
    pretrained: local-dir:outputs/runs/tiny-multitask/export
output: outputs/datasets/metaworld-6task-moves-model
