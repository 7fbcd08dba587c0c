# Run: clipft eval eval/direction.yaml --workers=1 --threads=1
# The direction tasks of the survey (eval/survey.yaml, docs/results.md): where the Goal oracle succeeds on
# >= 0.8 of the trials and no signal and noise of every size on <= 0.3. Each task's own gains (plate-slide-side:
# c 0.05, alpha 0.5, from the survey's gain study on MT1 seeds 0-1), 100 trials on MT1 seeds 5-6 (apart from the
# gain study's and from every training set), trials retired at their first success.
tasks: plate-slide-side
trials: 100
steps: 0
seed: 5
lockstep: 10
substeps: 8
stop_at_success: true
output: outputs/eval/direction
scorers:
- name: Goal
  kind: goal
# the best a scalar signal can do: the oracle's exact decrease of the squared distance, one numerator for every
# axis, as a CLIP scorer's R1 - R2 is (the paper's Goal has one per axis)
- name: Goal (scalar)
  kind: goal
  goal_signal: scalar
- name: No signal
  kind: none
- name: noise 1e-4
  kind: noise
  sigma: 1.0e-4
- name: noise 1e-3
  kind: noise
  sigma: 1.0e-3
- name: noise 1e-2
  kind: noise
  sigma: 1.0e-2
