kind: controller
preset: NMPC
description: "offset-free nonlinear MPC on the nominal model (CasADi, extra [mpc]), acting every 10 ms (a model-based reference)"
