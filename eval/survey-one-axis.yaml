# Run: clipft eval eval/survey-one-axis.yaml --workers=1 --threads=1
# The survey (eval/survey.yaml's 33 tasks, 20 trials a task on MT1 seed 0, trials retired at their first success)
# with clipft's one-axis probes (probe_one_axis, not the paper's), where a scalar signal scores the axis it moved:
# Goal (scalar) (a perfect scalar signal, as a CLIP scorer's R1 - R2), no signal and noise 1e-3, at the paper's
# gains (c 0.2, alpha 1) and at plate-slide-side's (c 0.05, alpha 0.5) (docs/results.md, the survey).
tasks: drawer-close,drawer-open,door-close,door-open,window-close,window-open,box-close,button-press,button-press-topdown,button-press-topdown-wall,button-press-wall,coffee-button,coffee-push,dial-turn,door-lock,door-unlock,faucet-close,faucet-open,hand-insert,handle-press,handle-press-side,handle-pull,lever-pull,plate-slide,plate-slide-back,plate-slide-back-side,plate-slide-side,push,push-back,push-wall,soccer,sweep,sweep-into
trials: 20
steps: 0
seed: 0
lockstep: 10
substeps: 8
stop_at_success: true
output: outputs/eval/survey-one-axis
scorers:
- {name: "Goal (scalar), one-axis", kind: goal, goal_signal: scalar, c: 0.2, alpha: 1.0, probe_one_axis: true}
- {name: "No signal, one-axis", kind: none, c: 0.2, alpha: 1.0, probe_one_axis: true}
- {name: "noise 1e-3, one-axis", kind: noise, sigma: 1.0e-3, c: 0.2, alpha: 1.0, probe_one_axis: true}
- {name: "Goal (scalar), one-axis, c 0.05", kind: goal, goal_signal: scalar, c: 0.05, alpha: 0.5, probe_one_axis: true}
- {name: "No signal, one-axis, c 0.05", kind: none, c: 0.05, alpha: 0.5, probe_one_axis: true}
- {name: "noise 1e-3, one-axis, c 0.05", kind: noise, sigma: 1.0e-3, c: 0.05, alpha: 0.5, probe_one_axis: true}
