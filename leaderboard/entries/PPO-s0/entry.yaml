kind: agent
path: baselines/trained/ppo-s0
description: plain PPO, training seed 0
