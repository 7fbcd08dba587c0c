# Run: clipft collect-moves datasets/demo-moves-model.yaml --resume   (after `clipft demo --task drawer-open`)
# Held-out moves of a model-driven controller: the demo's model with the paper's controller on
# drawer-open, MT1 seed 4000, 5 trials x 400 steps. The move signal measure predicts closed-loop
# success on such moves, not on Goal and no-signal ones (docs/results.md); score a model on them
# with `clipft eval ... --move_datasets='[outputs/demo/moves-model/drawer-open]'`.
task: drawer-open
trials: 5
steps: 400
seed: 4000
scorers:
- name: tiny (demo)
  kind: clip
  model:
    architecture: clipft-tiny-p16-112
    pretrained: local-dir:outputs/demo/run/export
output: outputs/demo/moves-model
