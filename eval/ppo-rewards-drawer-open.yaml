# Run: clipft eval eval/ppo-rewards-drawer-open.yaml --workers=1   (after the PPO runs of docs/score.md)
# PPO on each reward form and control, same budget, drawer-open; the CLIP rewards are the demo model's.
# 50 trials on MT1 seed 0 (training used seed 1000), the policy's mean action; the last three columns
# sample the actions as in training (deterministic: false), each trial from its own generator.
tasks: drawer-open
trials: 50
steps: 100
seed: 0
lockstep: 10
threads: 1
substeps: 8
output: outputs/eval/ppo-rewards-drawer-open
scorers:
- name: PPO, MetaWorld's shaped reward
  kind: ppo
  policy: outputs/ppo-rewards/drawer-open/metaworld/policy.zip
- name: PPO, sparse success
  kind: ppo
  policy: outputs/ppo-rewards/drawer-open/sparse/policy.zip
- name: PPO, reach term alone
  kind: ppo
  policy: outputs/ppo-rewards/drawer-open/reach/policy.zip
- name: PPO, noise + reach
  kind: ppo
  policy: outputs/ppo-rewards/drawer-open/noise-reach/policy.zip
- name: PPO, noise
  kind: ppo
  policy: outputs/ppo-rewards/drawer-open/noise/policy.zip
- name: PPO, CLIP signal
  kind: ppo
  policy: outputs/ppo-rewards/drawer-open/clip/policy.zip
- name: PPO, CLIP signal + reach
  kind: ppo
  policy: outputs/ppo-rewards/drawer-open/clip-reach/policy.zip
- name: PPO, CLIP progress
  kind: ppo
  policy: outputs/ppo-rewards/drawer-open/progress/policy.zip
- name: PPO, CLIP progress + reach
  kind: ppo
  policy: outputs/ppo-rewards/drawer-open/progress-reach/policy.zip
- name: PPO, MetaWorld's shaped reward, sampled
  kind: ppo
  deterministic: false
  policy: outputs/ppo-rewards/drawer-open/metaworld/policy.zip
- name: PPO, reach term alone, sampled
  kind: ppo
  deterministic: false
  policy: outputs/ppo-rewards/drawer-open/reach/policy.zip
- name: PPO, CLIP signal + reach, sampled
  kind: ppo
  deterministic: false
  policy: outputs/ppo-rewards/drawer-open/clip-reach/policy.zip
