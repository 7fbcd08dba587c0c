# Run: clipft collect datasets/rearrange.yaml && clipft train recipes/tiny-rearrange.yaml
# One tiny model for both rearrangement twins (section 5), from scratch on their 4,000 samples each: clipft's
# tiny ViT with 16-px patches at 160 px (100 tokens; the 224-px camera image resized to 160). A step's 128 frames
# are drawn as 16 groups of 8 frames of one task and the loss is taken on all 28 pairs inside each group (448
# pairs a step for the encoder work of 64; not the paper's sampling, data.group_size=0 is). Until 2026-12-15's
# sixth sitting the recipe trained clipft-tiny-p32-224 (32-px patches at 224 px, 49 tokens: add
# --model.architecture=clipft-tiny-p32-224), and until its fifth it drew independent pairs, a quarter of them
# two frames of one episode at most 2 samples apart (an option since removed; docs/experiments.md). With the
# follow controller the 160-px model moves the box twin to its goal in 0.90 of 1,050 trials (three training
# seeds), the 224-px one in 0.81.
# 37 minutes on one core with another training on the other (1.2 s a step; 42 minutes beside evaluations).
output: outputs/runs/tiny-rearrange
model:
  architecture: clipft-tiny-p16-160
  pretrained: ""
data:
  datasets:
  - outputs/datasets/rearrange/chair-rearrangement
  - outputs/datasets/rearrange/box-rearrangement
  validation_fraction: 0.1
  validation_pairs: 2000
  group_size: 8
steps: 1500
pairs_per_step: 64
learning_rate: 0.0005
weight_decay: 0.1
warmup_steps: 100
eval_every: 250
checkpoint_every: 250
threads: 1
seed: 0
