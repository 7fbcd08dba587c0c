# Run: clipft collect datasets/rearrange.yaml && clipft collect datasets/rearrange-heldout.yaml
#   && for s in 0 1 2; do clipft train recipes/tiny-rearrange.yaml --model.architecture=clipft-tiny-p32-224 --seed=$s
#   --output=outputs/runs/tiny-rearrange-p32-s$s; done
#   && clipft eval eval/rearrange-sim-ensemble.yaml
# The twins' suite (eval/rearrange-sim.yaml: the paper's protocol five times, 150 trials per cell) with
# ensembles of the tiny model (clipft's, not the paper's): the recipe's 224-px model (32-px patches, the recipe
# before 2026-12-15's sixth sitting) trained at seeds 0, 1 and 2, each column's
# signal the mean of its models' R1 - R2, its text accuracy A that of the mean margin.
# 12 min 38 s with --workers=2 --threads=1 on the 2-core machine beside one training job. Measured 2026-12-15:
# the ensembles succeed about as often as one model; their A is within 0.005 of each member's (README, "Ensembles").
tasks: chair-rearrangement,box-rearrangement
trials: 150
steps: 0
seed: 0
lockstep: 10
camera: corner4
image_size: 224
output: outputs/eval/rearrange-sim-ensemble
scorers:
- name: tiny x3 (finetune)
  kind: clip
  model:
    architecture: clipft-tiny-p32-224
    pretrained: local-dir:outputs/runs/tiny-rearrange-p32-s0/export
  ensemble:
  - architecture: clipft-tiny-p32-224
    pretrained: local-dir:outputs/runs/tiny-rearrange-p32-s1/export
  - architecture: clipft-tiny-p32-224
    pretrained: local-dir:outputs/runs/tiny-rearrange-p32-s2/export
- name: tiny x3 (finetune, follow)
  kind: clip
  follow: true
  model:
    architecture: clipft-tiny-p32-224
    pretrained: local-dir:outputs/runs/tiny-rearrange-p32-s0/export
  ensemble:
  - architecture: clipft-tiny-p32-224
    pretrained: local-dir:outputs/runs/tiny-rearrange-p32-s1/export
  - architecture: clipft-tiny-p32-224
    pretrained: local-dir:outputs/runs/tiny-rearrange-p32-s2/export
- name: tiny x2 (finetune, follow)
  kind: clip
  follow: true
  model:
    architecture: clipft-tiny-p32-224
    pretrained: local-dir:outputs/runs/tiny-rearrange-p32-s0/export
  ensemble:
  - architecture: clipft-tiny-p32-224
    pretrained: local-dir:outputs/runs/tiny-rearrange-p32-s1/export
text_accuracy_datasets:
- outputs/datasets/rearrange-heldout/chair-rearrangement
- outputs/datasets/rearrange-heldout/box-rearrangement
text_accuracy_pairs: 2000
