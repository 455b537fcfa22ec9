kind: agent
path: baselines/trained/td3-s0
description: plain TD3, training seed 0
