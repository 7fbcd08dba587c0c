# Run: clipft eval eval/direction-scalar.yaml --workers=1 --threads=1
# What a scalar signal can do on plate-slide-side (the survey's direction task) with the paper's controller: the
# Goal oracle's exact decrease of the squared distance as one number for the whole move (goal_signal: scalar, as a
# CLIP scorer's R1 - R2 is) at five gain settings and with clipft's follow and sign steps, beside the paper's
# per-axis Goal; 20 trials on MT1 seed 1 (the gain study's), 1,000 steps (docs/results.md, the survey).
tasks: plate-slide-side
trials: 20
steps: 1000
seed: 1
lockstep: 10
substeps: 8
stop_at_success: true
output: outputs/eval/direction-scalar
scorers:
- {name: "Goal c0.05 a0.5", kind: goal, c: 0.05, alpha: 0.5}
- {name: "scalar c0.05 a0.5", kind: goal, goal_signal: scalar, c: 0.05, alpha: 0.5}
- {name: "scalar c0.1 a0.5", kind: goal, goal_signal: scalar, c: 0.1, alpha: 0.5}
- {name: "scalar c0.2 a1", kind: goal, goal_signal: scalar, c: 0.2, alpha: 1.0}
- {name: "scalar c0.05 a0.25", kind: goal, goal_signal: scalar, c: 0.05, alpha: 0.25}
- {name: "scalar c0.02 a0.25", kind: goal, goal_signal: scalar, c: 0.02, alpha: 0.25}
- {name: "scalar c0.05 a0.5 follow", kind: goal, goal_signal: scalar, c: 0.05, alpha: 0.5, follow: true}
- {name: "scalar c0.05 a0.5 sign", kind: goal, goal_signal: scalar, c: 0.05, alpha: 0.5, sign_steps: true}
- {name: "scalar c0.05 a0.5 follow sign", kind: goal, goal_signal: scalar, c: 0.05, alpha: 0.5, follow: true, sign_steps: true}
