kind: agent
path: baselines/trained/ppo-residual-fit-robust-s0
description: "residual PPO on VUFSW-fit trained on randomised plants, delays, torque noise and response, measurement noise (configs/ppo_residual_fit_robust.yaml), seed 0"
