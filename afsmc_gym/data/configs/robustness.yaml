# Robustness benchmark (afsmc_gym.robustness): `afsmc-gym robustness --config configs/robustness.yaml`.
# Every value here is the built-in default (tests/robustness/test_robustness.py holds the two equal). Ranges [lo, hi] are
# drawn uniformly; every draw and every noise stream is a function of `seed`. Write 1.0e-3, not 1e-3.
seed: 2026
horizon: 20.0            # s per run
control_period: 0.001    # s; the controllers' dt follows it
substeps: 1              # RK4 plant steps per control period
torque_bound: 50.0       # N*m: share of runs whose applied |u_i| ever exceeds it (the env saturates at 100)
policies: [CSW, FSW, VUFSW, VUFSW-fit]
agents: []               # trained agents: run folders or model zips (baselines.agents.load_agent)
agent_monte_carlo: null  # Monte-Carlo scenarios per agent, the first ones (agents run one at a time); null: all
controller_config: null  # controller parameters (afsmc_gym.config layout); null: the paper's (section 5)

# All factors at once.
monte_carlo:
  n: 1000
  plant_relative: 0.2                 # m1, me, l1, lc1, lce, I1, Ie, delta_e each x U(0.8, 1.2)
  payload: [0.0, 0.5]                 # kg on the end effector (1.2 m from joint 2)
  disturbance_shapes: [square, sine, noise, step]   # equal odds; also: none
  disturbance_amplitude: [0.5, 2.0]   # rad/s^2 on both joints (paper: 1)
  disturbance_period: [0.5, 2.0]      # s (paper: 1); the noise is held over half a period
  step_time: [0.0, 10.0]              # s, for the step shape
  reference_amplitude: [0.5, 1.5]     # rad (paper: 1)
  reference_frequency: [0.5, 1.5]     # rad/s (paper: 1)
  initial_angle_offset: 0.5           # q_i(0) = 1 + U(-0.5, 0.5) rad
  initial_velocity_offset: 0.5        # dq_i(0) = U(-0.5, 0.5) rad/s
  measurement_noise_q: [0.0, 1.0e-3]  # rad, std of the angle noise (per scenario)
  measurement_noise_dq: [0.0, 1.0e-2] # rad/s, std of the rate noise

# One factor at a time; every other factor stays at the paper's value.
sweeps:
  m1: [-0.5, -0.25, 0.0, 0.25, 0.5]   # relative change: m1 * (1 + level)
  me: [-0.5, -0.25, 0.0, 0.25, 0.5]
  l1: [-0.5, -0.25, 0.0, 0.25, 0.5]
  lc1: [-0.5, -0.25, 0.0, 0.25, 0.5]
  lce: [-0.5, -0.25, 0.0, 0.25, 0.5]
  I1: [-0.5, -0.25, 0.0, 0.25, 0.5]
  Ie: [-0.5, -0.25, 0.0, 0.25, 0.5]
  delta_e: [-0.5, -0.25, 0.0, 0.25, 0.5]
  payload: [0.0, 0.25, 0.5, 1.0, 2.0]                 # kg
  disturbance_amplitude: [0.0, 0.5, 1.0, 2.0, 4.0, 8.0]  # square wave, period 1 s
  disturbance_period: [0.25, 0.5, 1.0, 2.0, 4.0]      # s, square wave of amplitude 1
  disturbance_shape: [none, square, sine, noise, step] # amplitude 1, period 1 s, step at 1 s
  reference_amplitude: [0.25, 0.5, 1.0, 1.5, 2.0]     # rad
  reference_frequency: [0.25, 0.5, 1.0, 2.0, 4.0]     # rad/s
  initial_angle: [-1.0, 0.0, 0.5, 1.0, 1.5, 2.0]      # q1(0) = q2(0), rad
  initial_velocity: [-2.0, -1.0, 0.0, 1.0, 2.0]       # dq1(0) = dq2(0), rad/s
  measurement_noise: [0.0, 1.0e-4, 3.0e-4, 1.0e-3, 3.0e-3]  # angle std (rad); rates 10x (rad/s)
