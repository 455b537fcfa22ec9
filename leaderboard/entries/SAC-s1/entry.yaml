kind: agent
path: baselines/trained/sac-s1
description: plain SAC, training seed 1
