kind: controller
preset: FSW
description: "FSW, the paper's scheme one (fuzzy switching term), section 5 parameters"
