# Run: clipft collect-moves datasets/rearrange-moves.yaml && clipft train recipes/tiny-rearrange-moves.yaml &&
#      clipft train recipes/tiny-box-finetune.yaml && clipft eval eval/box-ceiling.yaml [--seed=5|10]
# The box twin's controllers against their ceiling (not the paper's table): the Goal oracle in the paper's
# per-axis form and in the scalar form a CLIP signal has (one number for both axes: goal_signal: scalar),
# with the paper's controller (c = 0.02) and with clipft's follow at the box's follow gains (c = 0.05,
# alpha = 0.03, sign steps), beside recipes/tiny-rearrange-moves.yaml's model with each and that model
# fine-tuned on the box (recipes/tiny-box-finetune.yaml) with each. The scalar oracle
# is what a perfect CLIP-like signal reaches with that controller (a noisy model can land a little above
# it); where a model is close to it, a better signal needs a controller that does better with it too.
# 150 trials: the protocol (5 initial positions x 6 trials) on the positions of seeds 0-4; --seed=5 and
# --seed=10 give the next 150 each. The Goal columns render nothing (seconds); each model column takes
# about 75 s on one core.
tasks: box-rearrangement
trials: 150
steps: 0
seed: 0
lockstep: 10
camera: corner4
image_size: 224
output: outputs/eval/box-ceiling
scorers:
- name: Goal
  kind: goal
- name: Goal (scalar)
  kind: goal
  goal_signal: scalar
- name: Goal (scalar, follow)
  kind: goal
  goal_signal: scalar
  follow: true
- name: tiny (move pairs), paper's controller
  kind: clip
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-rearrange-moves/export
- name: tiny (move pairs, follow)
  kind: clip
  follow: true
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-rearrange-moves/export
- name: tiny (move pairs + box fine-tune), paper's controller
  kind: clip
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-box-finetune/export
- name: tiny (move pairs + box fine-tune, follow)
  kind: clip
  follow: true
  model:
    architecture: clipft-tiny-p16-160
    pretrained: local-dir:outputs/runs/tiny-box-finetune/export
text_accuracy_datasets: []
