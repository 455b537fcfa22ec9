"""The paper app: what the project reports about the paper's task beside the tables.

- :mod:`afsmc_gym.paper.bound`: the clairvoyant bound, the least IAE (and ITAE) any controller could reach on the
  paper's scenario under per-joint ISV budgets, by open-loop optimal control with the true plant and the known
  disturbance (CasADi, the optional extra ``[mpc]``).
- :mod:`afsmc_gym.paper.pareto`: Pareto dominance over IAE-ISV points, as pure functions.
- :mod:`afsmc_gym.paper.front`: ``afsmc-gym front``, every policy family swept along its trade-off and placed on
  the IAE-ISV plane with the bound as its floor (docs/front.md).

Nothing heavy is imported here: casadi, matplotlib and the evaluation harness load only when they are used.
"""

__all__: list[str] = []
