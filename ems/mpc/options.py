"""The MPC's option ranges, apart from the controller so that the registry can check options without
importing the controller (and through it the optimisers that import the registry)."""


def option_ranges(vehicle, preview: str = "full") -> dict:
    """Each ``MpcOptions`` field's range (lo, hi, unit, why) for ``vehicle`` at the information level
    ``preview`` (the horizon is ``--horizon``'s; only the options the level reads), checked by the command
    line before the MPC is built. The times bound the QP's size (one interval per
    ``coarse_s`` of the horizon, at least a second) and stay below an hour; OSQP's tolerance between 1e-9 and
    1e-2 (looser stops at a split that is not one; tighter is below its float resolution). The levels with a
    preview hold the train to it (``follow_reference``, ``catch_up_gain``); the one without reads the metered
    demand's moving mean over ``window_s``: at least ten seconds (a few control steps of metering; shorter
    follows each step's demand), at most an hour (longer mixes in other trains and other work)."""
    bat = vehicle.battery
    hour = (0.0, 3600.0, "s", "an hour at most")
    common = {"control_dt_s": (0.1, 60.0, "s", "a whole number of plant steps, at most a minute"),
              "fine_s": hour, "coarse_s": (1.0, 3600.0, "s", "one QP interval per coarse_s"), "block_s": hour,
              "min_on_s": hour, "share_on": (0.0, 1.0, "", "a share"), "share_stay": (0.0, 1.0, "", "a share"),
              "tracking_pp": (0.1, 100.0, "pp", "SOC deviation in percentage points"),
              "eps": (1e-9, 1e-2, "", "OSQP's tolerance"),
              "qp_max_iter": (10, 1_000_000, "", "OSQP iterations, a whole number"),
              "soc_end": (bat.soc_min, bat.soc_max, "", "the battery's SOC window"),
              "depot_charge": (0, 1, "", "1: the depot charges the battery from the grid after the duty, the "
                                         "engine does not")}
    if preview == "none":
        common["window_s"] = (10.0, 3600.0, "s", "ten seconds to an hour of metering")
    else:
        common["follow_reference"] = (0, 1, "", "0 or 1")
        common["catch_up_gain"] = (0.0, 100.0, "", "rated traction powers per relative speed deficit")
    return common


# defaults of ``ems.mpc.controller.MpcOptions`` that the tuning grid is centred on (defined here, read there)
DEFAULT_TRACKING_PP = 10.0
DEFAULT_BLOCK_S = 10.0


def tuning_grid(vehicle, preview: str = "full") -> list[dict]:
    """Candidates for ``ems compare --tune-on`` (``ems.studies.tuning``) at every information level, besides
    the defaults: the terminal SOC weight halved and doubled (``tracking_pp`` 5 and 20 pp, the SOC deviation
    at the horizon's end that doubles the price of stored energy: a stiffer pull follows the reference more
    closely, a looser one lets the horizon's own trade decide) and the rounding's block doubled (``block_s``
    20 s: fewer, longer engine runs; the runner-up of 10, 20 and 30 s when the default was set on the
    shipped duties, README). Three candidates and the defaults, because each is a whole MPC run of a tuning
    duty (tens of seconds). The same candidates serve every level and vehicle (the arguments are the
    interface of every strategy's grid)."""
    return [{"tracking_pp": 0.5 * DEFAULT_TRACKING_PP}, {"tracking_pp": 2.0 * DEFAULT_TRACKING_PP},
            {"block_s": 2.0 * DEFAULT_BLOCK_S}]
