kind: agent
path: baselines/trained/ppo-residual-fit-s2
description: residual PPO on VUFSW-fit, training seed 2
