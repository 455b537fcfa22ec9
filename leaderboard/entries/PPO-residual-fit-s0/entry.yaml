kind: agent
path: baselines/trained/ppo-residual-fit-s0
description: residual PPO on VUFSW-fit, training seed 0
