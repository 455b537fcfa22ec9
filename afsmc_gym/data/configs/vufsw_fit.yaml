# VUFSW-fit: VUFSW with M = [20.0, 7.3]; everything else is the paper's section 5.
# Source: fitted: the best cell of `afsmc-gym fit` (the (M_1, M_2) grid 2..30 x 2..20 in steps of 1, then 16..28 x 6..8 in steps of 0.5 x 0.1) against Tables 2-3, distance x1.111; every other parameter is section 5's.
# Generated from afsmc_gym.config.preset_yaml(); the preset in afsmc_gym/config.py is the source of truth
# (tests/core/test_config.py checks that this file equals it). Load with afsmc_gym.config.load_configs.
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
