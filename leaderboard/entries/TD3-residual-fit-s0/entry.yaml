kind: agent
path: baselines/trained/td3-residual-fit-s0
description: residual TD3 on VUFSW-fit, training seed 0
