# Run: clipft eval eval/direction-one-axis.yaml --workers=1 --threads=1
# eval/direction.yaml with clipft's one-axis probes (controller.probe_one_axis, not the paper's): each random move
# along one axis, the gradient move along the axis probed, so that a scalar signal (one number a move, as a CLIP
# scorer's R1 - R2) scores the axis that moved. Goal, Goal (scalar), no signal and noise of three sizes,
# plate-slide-side with its own gains, 100 trials on MT1 seeds 5-6, trials retired at their first success.
tasks: plate-slide-side
trials: 100
steps: 0
seed: 5
lockstep: 10
substeps: 8
stop_at_success: true
output: outputs/eval/direction-one-axis
controller:
  probe_one_axis: true
scorers:
- name: Goal
  kind: goal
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
