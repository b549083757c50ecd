"""The fuel-optimal split over a duty known in advance: its demand (``demand``), the plant's source side
in CasADi (``casadi_plant``), the NLP (``nlp``), dynamic programming (``dp``), the lower bound (``bound``),
the plan follower that replays a plan in the simulator (``plan_follower``) and plan-and-replay (``optimize``)."""
