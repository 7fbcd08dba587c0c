# Run: clipft collect datasets/rearrange-randomised.yaml [--resume]
# Domain randomisation of the twins' training data: datasets/rearrange.yaml's rollouts (the same seed, so the
# same starts and moves) with each rollout's images perturbed at the middle level of the four kinds that broke
# the clean model (docs/results.md, robustness): camera pose (2 cm, 3 deg), light (+-30%, 20 deg, tint 0.2),
# the surfaces' colours (0.3) and sensor noise (5 grey levels), all four at once, drawn per rollout.
# For recipes/tiny-rearrange-randomised.yaml, which trains on it beside the clean data.
task: chair-rearrangement,box-rearrangement
samples: 4000
output: outputs/datasets/rearrange-randomised
threshold: 0.001
image_size: 224
camera: corner4
seed: 1000
episode_steps: 30
behaviour:
  end_tolerance: 0.03
  end_dwell_steps: 1
  phase_step_limit: 40
perturbation:
  camera: middle
  light: middle
  colours: middle
  noise: middle
