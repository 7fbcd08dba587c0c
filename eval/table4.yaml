# Run: clipft baseline ppo recipes/baselines/ppo-multitask.yaml && clipft train recipes/tiny-multitask.yaml && clipft eval eval/table4.yaml
# The paper's Table 4 regenerated whole on the same trials: the PPO baseline, the Goal oracle, the
# signal-free controller and clipft's tiny fine-tuned model (its signal used within 3 cm of the handle),
# six MetaWorld tasks x 100 trials, plus Table 5 (text accuracy) on the held-out datasets.
tasks: all
trials: 100
steps: 0
seed: 0
lockstep: 10
substeps: 8
camera: corner4
image_size: 224
output: outputs/eval/table4
scorers:
- name: PPO
  kind: ppo
  policy: outputs/runs/ppo-multitask/policy.zip
- name: Goal
  kind: goal
- name: No signal
  kind: none
- name: tiny (finetune), signal within 3 cm
  kind: clip
  model:
    architecture: clipft-tiny-p16-112
    pretrained: local-dir:outputs/runs/tiny-multitask/export
  signal_radius: 0.03
text_accuracy_datasets:
- outputs/datasets/metaworld-6task-heldout/drawer-close
- outputs/datasets/metaworld-6task-heldout/drawer-open
- outputs/datasets/metaworld-6task-heldout/door-close
- outputs/datasets/metaworld-6task-heldout/door-open
- outputs/datasets/metaworld-6task-heldout/window-close
- outputs/datasets/metaworld-6task-heldout/window-open
text_accuracy_pairs: 2000
