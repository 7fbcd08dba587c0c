# Run: clipft eval eval/ppo-rewards-door-open-1200.yaml --workers=1   (after the 1,200-episode door-open runs of docs/score.md)
# door-open with three times the budget (1,200 episodes): MetaWorld's reward, the reach term alone and the CLIP
# signal + reach (recipes/ppo-reward.yaml's model). 50 trials on MT1 seed 0, mean action, then sampled actions.
tasks: door-open
trials: 50
steps: 100
seed: 0
lockstep: 10
threads: 1
substeps: 8
output: outputs/eval/ppo-rewards-door-open-1200
scorers:
- name: PPO, MetaWorld's shaped reward
  kind: ppo
  policy: outputs/ppo-rewards/door-open-1200/metaworld/policy.zip
- name: PPO, reach term alone
  kind: ppo
  policy: outputs/ppo-rewards/door-open-1200/reach/policy.zip
- name: PPO, CLIP signal + reach
  kind: ppo
  policy: outputs/ppo-rewards/door-open-1200/clip-reach/policy.zip
- name: PPO, MetaWorld's shaped reward, sampled
  kind: ppo
  deterministic: false
  policy: outputs/ppo-rewards/door-open-1200/metaworld/policy.zip
- name: PPO, reach term alone, sampled
  kind: ppo
  deterministic: false
  policy: outputs/ppo-rewards/door-open-1200/reach/policy.zip
- name: PPO, CLIP signal + reach, sampled
  kind: ppo
  deterministic: false
  policy: outputs/ppo-rewards/door-open-1200/clip-reach/policy.zip
