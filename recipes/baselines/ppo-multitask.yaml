# Run: clipft baseline ppo recipes/baselines/ppo-multitask.yaml
# The paper's PPO baseline (section 4.2, Table 2): one policy for the six tasks, 3,000 episodes of
# 500 control steps of 0.1 s (1.5e6 control steps). Continue an interrupted run:
#   clipft baseline ppo outputs/runs/ppo-multitask/config.yaml --resume
# Evaluate it as a column: scorers: [{name: PPO, kind: ppo, policy: outputs/runs/ppo-multitask/policy.zip}]
output: outputs/runs/ppo-multitask
tasks: all
episodes: 3000          # Table 2: number of episodes
episode_steps: 500      # control steps: 1.5e6 images / 3,000 episodes
substeps: 8             # MetaWorld steps per control step: the paper's 0.1 s (as clipft eval's substeps)
envs: 4
update_steps: 2000      # the minimal PPO code's update_timestep = 4 x max_ep_len
epochs: 80              # Table 2's "number of episodes for update: 80", read as K_epochs
batch_size: 0           # the whole update in one batch, as the minimal PPO code
gamma: 0.99             # Table 2
gae_lambda: 1.0         # Monte Carlo returns, as the minimal PPO code
clip_range: 0.2         # Table 2
actor_learning_rate: 0.001    # Table 2
critic_learning_rate: 0.0003  # Table 2
entropy_coef: 0.01
value_coef: 0.5
normalize_reward: true
max_grad_norm: 0.0
action_std: 0.6
hidden: 128
seed: 1000
threads: 1
checkpoint_every: 200
keep_checkpoints: 2
