kind: controller
preset: VUFSW
description: "VUFSW, the paper's scheme two (variable universe switching term), section 5 parameters"
