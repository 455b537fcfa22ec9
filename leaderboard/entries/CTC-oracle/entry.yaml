kind: controller
preset: CTC-oracle
reference: true
description: "REFERENCE, NOT RANKED: computed torque with the true plant and a preview of the disturbance (knows what no entry may know)"
