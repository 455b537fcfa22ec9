kind: controller
preset: CSW
description: "CSW, the comparison controller of ref. [21] (eta sign(s) switching), section 5 parameters"
