# Run: clipft eval eval/survey.yaml --workers=1 --threads=1
# The survey of MetaWorld v3 with the paper's controller (gripper held closed, the approach term toward the
# task's object obs[4:7]): the Goal oracle, no signal and Gaussian noise of three sizes in place of a signal,
# 20 trials a task on MT1 seed 0, each task's own step budget (the paper's six: 1,000 or 500; the others:
# MetaWorld's 500), trials retired at their first success. The direction tasks are those where Goal >= 0.8
# and the best of no signal and noise <= 0.3 (docs/results.md, the survey). The 15 tasks that need a grasp
# and reach / reach-wall (the goal is the hand's, there is no object) are not attempted. Every column sets
# the paper's gains (c 0.2, alpha 1), which take precedence over a task's own (plate-slide-side's).
tasks: drawer-close,drawer-open,door-close,door-open,window-close,window-open,box-close,button-press,button-press-topdown,button-press-topdown-wall,button-press-wall,coffee-button,coffee-push,dial-turn,door-lock,door-unlock,faucet-close,faucet-open,hand-insert,handle-press,handle-press-side,handle-pull,lever-pull,plate-slide,plate-slide-back,plate-slide-back-side,plate-slide-side,push,push-back,push-wall,soccer,sweep,sweep-into
trials: 20
steps: 0
seed: 0
lockstep: 10
substeps: 8
stop_at_success: true
output: outputs/eval/survey
scorers:
- name: Goal
  kind: goal
  c: 0.2
  alpha: 1.0
# the best a scalar signal can do (one numerator for every axis, as a CLIP scorer's R1 - R2)
- name: Goal (scalar)
  kind: goal
  goal_signal: scalar
  c: 0.2
  alpha: 1.0
- name: No signal
  kind: none
  c: 0.2
  alpha: 1.0
- name: noise 1e-4
  kind: noise
  c: 0.2
  alpha: 1.0
  sigma: 1.0e-4
- name: noise 1e-3
  kind: noise
  c: 0.2
  alpha: 1.0
  sigma: 1.0e-3
- name: noise 1e-2
  kind: noise
  c: 0.2
  alpha: 1.0
  sigma: 1.0e-2
