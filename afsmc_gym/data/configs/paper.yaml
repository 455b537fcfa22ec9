# Controller parameters of the paper, section 5 (generated from afsmc_gym.config.paper_yaml();
# the dataclass defaults in afsmc_gym/config.py are the source of truth;
# tests/core/test_config.py checks that this file equals them).
CSW:
  lam: [5.0, 5.0]
  gamma1: 1.0
  gamma: 1.0
  Me: [2.0, 1.0]
  theta_e0: 0.0
  omega_hat0: [0.0, 0.0]
  eq_universe: 1.0
  eq_sets: 3
  projection: true
  eta: [13.0, 6.0]
  k0: 0.0
  csw_omega_hat: false
FSW:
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
  gamma2: 8.0
  Ms: [50.0, 20.0]
  fsw_contracted_input: false
VUFSW:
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
  M: [2.0, 2.0]
  beta0: [5.0, 1.0]
