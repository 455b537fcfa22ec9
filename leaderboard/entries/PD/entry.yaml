kind: controller
preset: PD
description: "joint-space PD on the linearised nominal model, critically damped at wn = 10 rad/s (a model-based reference)"
