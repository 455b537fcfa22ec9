kind: agent
path: baselines/trained/ppo-residual-s2
description: residual PPO on VUFSW, training seed 2
