# Run: clipft collect datasets/rearrange.yaml && clipft collect datasets/rearrange-randomised.yaml && clipft train recipes/tiny-rearrange-randomised.yaml
# recipes/tiny-rearrange.yaml trained for perturbed cameras (domain randomisation): the same model, steps and
# loss on the clean data and on datasets/rearrange-randomised.yaml's (the same rollouts, each with its images
# perturbed: camera pose, light, surface colours and sensor noise at the middle level). A group's 8 frames are
# drawn from a twin's clean and perturbed frames together, so its pairs compare looks as well as distances.
# The perturbed rollouts repeat the clean ones' states, so validation A counts a clean frame whose perturbed
# copy is in training (and the other way round): held-out A comes from datasets/rearrange-heldout.yaml.
output: outputs/runs/tiny-rearrange-randomised
model:
  architecture: clipft-tiny-p16-160
  pretrained: ""
data:
  datasets:
  - outputs/datasets/rearrange/chair-rearrangement
  - outputs/datasets/rearrange/box-rearrangement
  - outputs/datasets/rearrange-randomised/chair-rearrangement
  - outputs/datasets/rearrange-randomised/box-rearrangement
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
