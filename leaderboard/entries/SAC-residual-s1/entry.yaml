kind: agent
path: baselines/trained/sac-residual-s1
description: residual SAC on VUFSW, training seed 1
