# Run: clipft collect datasets/rearrange.yaml && clipft collect datasets/rearrange-heldout.yaml && clipft train recipes/tiny-rearrange.yaml && clipft collect-moves datasets/rearrange-moves.yaml && clipft collect-moves datasets/rearrange-moves-heldout.yaml && clipft train recipes/tiny-rearrange-moves.yaml && clipft train recipes/tiny-chair-moves.yaml && clipft collect datasets/rearrange-away.yaml && clipft train recipes/tiny-chair-away.yaml && clipft train recipes/tiny-box-finetune.yaml && clipft eval eval/rearrange-sim.yaml
# Simulated twins of the paper's real-robot tasks (section 5, Tables 7-8): chair- and box-rearrangement,
# the paper's protocol of 5 initial positions x 6 trials, 200 steps of 0.2 s (chair) and 50 of 1.0 s (box),
# each task's own gains (c = 0.1, c = 0.02); the tiny model (16-px patches at 160 px) fine-tuned on 4,000 samples per twin.
# 150 trials: the protocol five times, on the initial positions of seeds 0-4 (one 30-trial cell moves by
# 0.3 on random moves alone); table.md gives each seed's 30 trials and the pooled rate with its interval.
# The fourth column drives the same model with clipft's follow controller; the fifth is the model of
# recipes/tiny-rearrange-moves.yaml with the paper's controller; the sixth, on the chair only, that of
# recipes/tiny-chair-moves.yaml (the same recipe on the chair alone); the seventh and eighth, on the chair
# only, that of recipes/tiny-chair-away.yaml (with data of the chair leaving the view, those out of view under
# one label) with follow and with the paper's controller; the ninth, on the box only, the fifth's model
# fine-tuned on the box (recipes/tiny-box-finetune.yaml) with follow. --trials=30 runs the protocol once.
tasks: chair-rearrangement,box-rearrangement
trials: 150
steps: 0
seed: 0
lockstep: 10
camera: corner4
image_size: 224
output: outputs/eval/rearrange-sim
scorers:
- name: Goal
  kind: goal
- name: No signal
  kind: none
- name: tiny (finetune)
  kind: clip
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-rearrange/export
# clipft's follow controller (not the paper's): a gradient move is repeated while its own signal says it
# helped, with the box's follow gains (c = 0.05, alpha = 0.03, sign steps; the chair keeps c = 0.1)
- name: tiny (finetune, follow)
  kind: clip
  follow: true
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-rearrange/export
# recipes/tiny-rearrange-moves.yaml's model (move pairs from the twins' controller moves) with the paper's controller
- name: tiny (move pairs), paper's controller
  kind: clip
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-rearrange-moves/export
# recipes/tiny-chair-moves.yaml's model (the chair twin's data and moves alone) with the paper's controller
- name: tiny (chair only), paper's controller
  kind: clip
  tasks: chair-rearrangement
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-chair-moves/export
# recipes/tiny-chair-away.yaml's model (also the chair leaving the view) with follow and the paper's controller
- name: tiny (chair only + away data), follow
  kind: clip
  tasks: chair-rearrangement
  follow: true
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-chair-away/export
- name: tiny (chair only + away data), paper's controller
  kind: clip
  tasks: chair-rearrangement
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-chair-away/export
- name: tiny (move pairs + box fine-tune, follow)
  kind: clip
  tasks: box-rearrangement
  follow: true
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-box-finetune/export
text_accuracy_datasets:
- outputs/datasets/rearrange-heldout/chair-rearrangement
- outputs/datasets/rearrange-heldout/box-rearrangement
text_accuracy_pairs: 2000
