kind: agent
path: baselines/trained/sac-residual-s0
description: residual SAC on VUFSW, training seed 0
