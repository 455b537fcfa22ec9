kind: agent
path: baselines/trained/td3-s2
description: plain TD3, training seed 2
