kind: agent
path: baselines/trained/ppo-residual-fit-s1
description: residual PPO on VUFSW-fit, training seed 1
