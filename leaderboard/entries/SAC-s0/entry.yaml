kind: agent
path: baselines/trained/sac-s0
description: plain SAC, training seed 0
