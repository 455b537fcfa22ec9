# The model-based references beside the paper's controllers (docs/references.md): their defaults and the
# plain forms CTC-plain and NMPC-plain (generated from afsmc_gym.config.references_yaml(); the dataclasses
# in afsmc_gym/config.py are the source of truth; tests/controllers/test_references.py checks that this
# file equals them). model = [a1, a2, a3, a4] of (5.3) is the paper's plant: the nominal model, kept on
# every plant.
PD:
  model: [3.34, 0.97, 1.0392304845413265, 0.5999999999999999]
  wn: 10.0
  zeta: 1.0
  q2_lin: 0.0
CTC:
  model: [3.34, 0.97, 1.0392304845413265, 0.5999999999999999]
  wn: 10.0
  integral: false
  observer_bandwidth: 200.0
  torque_limit: 100.0
CTC-plain:
  model: [3.34, 0.97, 1.0392304845413265, 0.5999999999999999]
  wn: 10.0
  integral: false
  observer_bandwidth: 0.0
  torque_limit: 100.0
NMPC:
  model: [3.34, 0.97, 1.0392304845413265, 0.5999999999999999]
  period: 0.01
  horizon: 20
  model_substeps: 1
  q: [10000.0, 10000.0]
  qd: [10.0, 10.0]
  r: 0.01
  terminal: 10.0
  u_max: 100.0
  observer: true
  observer_bandwidth: 100.0
  solver: gn-active
  max_iter: 1
  codegen: true
NMPC-plain:
  model: [3.34, 0.97, 1.0392304845413265, 0.5999999999999999]
  period: 0.01
  horizon: 20
  model_substeps: 1
  q: [10000.0, 10000.0]
  qd: [10.0, 10.0]
  r: 0.01
  terminal: 10.0
  u_max: 100.0
  observer: false
  observer_bandwidth: 100.0
  solver: gn-active
  max_iter: 1
  codegen: true
CTC-oracle: {wn: 10.0}
