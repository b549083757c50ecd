"""The fuel-optimal split over a duty known in advance: its demand (``demand``), the plant's source side
in CasADi (``casadi_plant``), what an engine start costs (``start_cost``), dynamic programming (``dp``), the NLP
(``nlp``: the DP's engine sequence, ``seed``, then one solve of ``split_problem``), the lower bound (``bound``),
the plan follower that replays a plan in the simulator (``plan_follower``) and plan-and-replay (``optimize``)."""
