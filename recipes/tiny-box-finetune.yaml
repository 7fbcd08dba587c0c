# Run: clipft train recipes/tiny-rearrange-moves.yaml && clipft train recipes/tiny-box-finetune.yaml
# recipes/tiny-rearrange-moves.yaml's model fine-tuned on the box twin alone (not the paper's): 750 more steps
# of the same loss on the box's 4,000 samples and 32 of its controller moves a step, from a learning rate of
# 2e-4. The shared model's box validation was still rising when its schedule ended; these steps take its
# held-out move agreement on the box from 0.82 to 0.86. The box's model with both controllers in
# eval/box-ceiling.yaml (follow in eval/rearrange-sim.yaml). 34 minutes on one core beside another training.
output: outputs/runs/tiny-box-finetune
model:
  architecture: clipft-tiny-p16-160
  pretrained: local-dir:outputs/runs/tiny-rearrange-moves/export
data:
  datasets:
  - outputs/datasets/rearrange/box-rearrangement
  validation_fraction: 0.1
  validation_pairs: 2000
  group_size: 8
  move_datasets:
  - outputs/datasets/rearrange-moves/box-rearrangement
  move_pairs: 32
  validation_moves:
  - outputs/datasets/rearrange-moves-heldout/box-rearrangement
steps: 750
pairs_per_step: 64
learning_rate: 0.0002
weight_decay: 0.1
warmup_steps: 50
eval_every: 250
checkpoint_every: 250
threads: 1
seed: 0
