kind: agent
path: leaderboard/entries/PPO-robust-s0/run
description: "plain PPO trained on randomised plants, delays, torque noise and response, measurement noise (configs/ppo_robust.yaml), seed 0"
