kind: controller
preset: CTC
description: "computed torque with the nominal model and a disturbance observer, poles at -10 rad/s (a model-based reference)"
