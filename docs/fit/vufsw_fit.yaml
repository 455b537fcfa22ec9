# VUFSW with the bound on beta fitted by `afsmc-gym fit`: best cell (20, 7.3) of the fine grid,
# distance to the paper's VUFSW rows x1.1108. Everything else is the paper's section 5.
VUFSW-fit:
  lam: [5.0, 5.0]
  gamma1: 1.0
  gamma: 1.0
  Me: [2.0, 1.0]
  theta_e0: 0.0
  omega_hat0: [0.0, 0.0]
  eq_universe: 1.0
  eq_sets: 3
  projection: true
  theta_s0: [-3.0, -2.0, -1.0, 0.0, 1.0, 2.0, 3.0]
  sw_universe: 2.0
  vu_lambda: 0.95
  vu_k: 1.0
  gamma3: 8.0
  M: [20.0, 7.3]
  beta0: [5.0, 1.0]
