kind: agent
path: baselines/trained/sac-s2
description: plain SAC, training seed 2
