kind: controller
preset: VUFSW-fit
description: "VUFSW with its bound on beta fitted to the paper's Tables 2-3"
