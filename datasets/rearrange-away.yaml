# Run: clipft collect datasets/rearrange-away.yaml
# The chair twin driven away first and up to 1 m past its start (not the paper's): the chair leaving the
# camera's view, which datasets/rearrange.yaml's rollouts (between the start and the table) never show.
# 500 samples for recipes/tiny-chair-away.yaml, seed 5000 (apart from collection 1000 up, held-out 2000,
# moves 3000 and 4000, evaluation 0 up); 10 s on one core.
task: chair-rearrangement
samples: 500
output: outputs/datasets/rearrange-away
threshold: 0.001
image_size: 224
camera: corner4
seed: 5000
episode_steps: 30
behaviour:
  end_tolerance: 0.03
  end_dwell_steps: 1
  phase_step_limit: 40
  start_away: 1.0
  away_overshoot: 1.0
