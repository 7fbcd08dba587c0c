# Run: clipft eval eval/ppo-clip-reward.yaml   (after the two PPO runs of docs/score.md; ~1 min here)
# PPO trained on the demo model's CLIP reward beside PPO trained on MetaWorld's reward, same budget, drawer-open.
tasks: drawer-open
trials: 50
steps: 100
seed: 0
lockstep: 10
threads: 1
substeps: 8
output: outputs/eval/ppo-clip-reward
scorers:
- name: PPO (MetaWorld reward)
  kind: ppo
  policy: outputs/ppo-compare/metaworld/policy.zip
- name: PPO (CLIP reward)
  kind: ppo
  policy: outputs/ppo-compare/clip/policy.zip
