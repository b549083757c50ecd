"""The public Python API: the calls the ``ems`` command line is made of, for scripts and notebooks.

Every name here is re-exported by the package (``import ems; ems.simulate(...)``) and listed in
``ems.__all__``; everything else in ``sim`` and ``ems`` is internal and may change. Units are SI inside,
and every argument and figure carries its unit in its name (``dt_s`` [s], ``fuel_kg`` [kg], ``soc_end`` [1],
``p_charge_W`` [W]). Relative file names are taken from the working directory, as the command line takes
them; the shipped cases are in the repository's ``cases/``.

A session, from the repository's folder::

    import ems
    vehicle = ems.load_vehicle("cases/vehicles/hybrid744.toml")
    duty = ems.load_duty("cases/duties/duty5.toml")
    rule = ems.simulate(vehicle, duty, "battery-preferred")
    best = ems.optimize(vehicle, duty, method="nlp")
    bound = ems.lower_bound(vehicle, duty)
    print(ems.gap_pct(rule.fuel_soc_corrected_kg, bound.fuel_kg))

The command line is a thin layer over these calls: each subcommand parses its options, checks them (one
line and exit 2 for bad input), calls the function below and prints its ``to_dict()`` (``--json``) or a
text summary of it. The same arguments give the same figures.
"""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

from ems import registry
from ems.runs import (
    Comparison,
    LowerBound,
    Optimum,
    Reproduction,
    Run,
    Sweep,
    WearFront,
)
from sim.cases.duties import duty_from_dict, load_duty
from sim.cases.perturbations import perturbed
from sim.cases.vehicles import load_vehicle, vehicle_from_dict

__all__ = [
    "load_vehicle", "vehicle_from_dict", "load_duty", "duty_from_dict", "perturb", "strategies",
    "simulate", "run_mpc", "optimize", "wear_front", "lower_bound", "own_bound", "gap_pct", "compare", "reproduce",
    "sweep", "Run", "Optimum", "WearFront", "LowerBound", "Comparison", "Reproduction", "Sweep", "RunSummary",
    "CaseError",
]

from sim.cases.errors import CaseError  # noqa: E402  (re-exported: the error of a malformed case)
from sim.results import RunSummary  # noqa: E402  (re-exported: the typed summary of a run)

PLANT_DT_S = 0.1   # the plant step of the shipped cases and of every replay of a plan [s]


def strategies(family: str | None = None) -> tuple[str, ...]:
    """The strategies' names, in the order the reports show them.

    Parameters
    ----------
    family : {None, "rule", "mpc", "plan", "bound"}
        Only those of one family: ``rule`` (the paper's rules, simulated as they are), ``mpc`` (the
        receding-horizon controller), ``plan`` (offline optima replayed: ``nlp``, ``dp``), ``bound``.

    Returns
    -------
    tuple of str

    Examples
    --------
    >>> import ems
    >>> ems.strategies("rule")
    ('conventional', 'diesel-preferred', 'battery-preferred', 'ecms', 'a-ecms')
    """
    return registry.names(family)


def perturb(duty, *names: str):
    """The duty as it really happens: each perturbation of ``names`` applied in turn (``sim.cases.perturbations``).

    Parameters
    ----------
    duty : sim.cases.duties.Duty
        The duty as planned (it is left as it is).
    *names : {"heavier", "extra-stop", "longer-dwells"}
        ``heavier``: every hauled load +20 % [kg]; ``extra-stop``: an unplanned 120-s stop halfway along the
        longest movement; ``longer-dwells``: every dwell +50 % [s].

    Returns
    -------
    sim.cases.duties.Duty
        A new duty, its name suffixed (``duty5+heavier``).

    Examples
    --------
    >>> import ems
    >>> duty = ems.load_duty("cases/duties/duty6.toml")
    >>> ems.perturb(duty, "heavier", "extra-stop").name
    'duty6+heavier+extra-stop'
    """
    return perturbed(duty, *names)


def _need_battery(vehicle, what: str):
    if not vehicle.battery.present:
        raise ValueError(f"vehicle {vehicle.name!r} has no battery: {what}")


def simulate(vehicle, duty, strategy="battery-preferred", *, dt_s: float = PLANT_DT_S, log_every: int = 1,
             perturb: tuple = (), horizon_s: float | None = None, economics="default", **options) -> Run:
    """Simulate a duty with a vehicle under a strategy (``ems simulate``), priced at ``economics``.

    Parameters
    ----------
    vehicle : sim.cases.params.Vehicle
        From ``load_vehicle`` or ``vehicle_from_dict``.
    duty : sim.cases.duties.Duty
        From ``load_duty`` or ``duty_from_dict`` (a distance-based duty or a measured speed trace).
    strategy : str or sim.control.Controller
        A strategy's name (``strategies()``): a rule (``conventional`` for a vehicle without a battery,
        ``diesel-preferred``, ``battery-preferred``), ``mpc`` (``run_mpc``) or ``nlp`` / ``dp`` (the optimal
        plan, ``optimize``, replayed); or a controller object of your own (``sim.control``).
    dt_s : float
        Plant step [s] (0.1 s; 1 ms to 1 s resolve the engine and the train).
    log_every : int
        Log every N-th step [1] (the accounts and the summary use every step; a long run keeps memory in
        proportion to the rows logged).
    perturb : tuple of str
        Run the duty as it really happens (``perturb``); the MPC still previews it as planned.
    horizon_s : float, optional
        The MPC's preview [s] (default 120 s; ``math.inf``: the whole duty).
    economics : str or pathlib.Path or sim.cases.economics.Economics or None
        The prices of the run's cost keys (``Run.costs``: battery wear, cost per shift and per year, CO2) and the
        depot's charger (``depot_charge=1``); "default": the shipped ``cases/economics/cz_2024.toml``; None:
        no costs.
    **options
        The strategy's options in SI units, e.g. ``soc_start=0.4`` [1], ``min_on_s=300`` [s],
        ``p_charge_W=250e3`` [W], ``cooldown_s=300`` [s]; each is checked against its range
        (``registry.option_ranges``).

    Returns
    -------
    Run
        Its summary (``run.summary``, a ``RunSummary``), the fuel at the start SOC
        (``run.fuel_soc_corrected_kg`` [kg]), the time series (``run.to_pandas()``) and ``run.to_dict()``,
        the object ``ems simulate --json`` prints.

    Raises
    ------
    ValueError
        An unknown strategy or option, an option outside its range, a hybrid strategy on a vehicle
        without a battery.

    Examples
    --------
    >>> import ems
    >>> vehicle = ems.load_vehicle("cases/vehicles/hybrid744.toml")
    >>> run = ems.simulate(vehicle, ems.load_duty("cases/duties/duty6.toml"), "battery-preferred")
    >>> run.completed, run.summary.engine_starts
    (True, 1)
    >>> 4.0 < run.fuel_soc_corrected_kg < 9.0                          # [kg]
    True
    """
    run = _simulate(vehicle, duty, strategy, dt_s=dt_s, log_every=log_every, perturb=perturb, horizon_s=horizon_s,
                    **options)
    return run if economics is None else run.with_economics(_economics(economics))


def _economics(economics):
    """``economics`` loaded: a file (``"default"``: the shipped one) or an already loaded one."""
    if not isinstance(economics, (str, Path)):
        return economics
    from ems.commands.arguments import ECONOMICS, economics_file
    from sim.cases.economics import load_economics
    return load_economics(economics_file(ECONOMICS if economics == "default" else economics))


def _simulate(vehicle, duty, strategy, *, dt_s, log_every, perturb, horizon_s, **options) -> Run:
    """``simulate`` without the prices."""
    if not isinstance(strategy, str):        # a controller of the user's own
        from sim.simulator import simulate as run
        return Run(run(vehicle, _perturbed(duty, perturb), strategy, dt_s=dt_s, log_every=log_every))
    family = registry.get(strategy).family
    if horizon_s is not None and family != "mpc":
        raise ValueError(f"horizon_s: only the mpc previews the duty; strategy {strategy!r} has no horizon")
    if family == "mpc":
        return run_mpc(vehicle, duty, horizon_s=horizon_s, perturb=perturb, dt_s=dt_s, log_every=log_every,
                       preview=registry.get(strategy).preview or "full",
                       **options)
    if family == "plan":
        if options or perturb:
            raise ValueError(f"strategy {strategy!r}: a plan is made for the duty it replays and takes no "
                             "options (optimize() sets the plan's)")
        return optimize(vehicle, duty, method=strategy, sim_dt_s=dt_s, log_every=log_every).replay
    if family != "rule":
        raise ValueError(f"strategy {strategy!r} is not simulated; use lower_bound()")
    if strategy != "conventional":
        _need_battery(vehicle, f"strategy {strategy!r} needs one")
    opts = registry.check_options(strategy, options, vehicle)
    # the duty as planned: a strategy tuned to the duty (``ecms``'s factor) sees the plan, not the perturbation
    controller = registry.make_controller(strategy, vehicle, duty=duty, dt_s=dt_s, **opts)
    from sim.simulator import simulate as run
    return Run(run(vehicle, _perturbed(duty, perturb), controller, dt_s=dt_s, log_every=log_every))


def _perturbed(duty, names):
    """``perturb(duty, *names)`` of a sequence of names (a single name is one perturbation)."""
    if isinstance(names, str):
        names = (names,)
    return perturb(duty, *names)


def run_mpc(vehicle, duty, *, horizon_s: float | None = None, perturb: tuple = (), actual=None,
            dt_s: float = PLANT_DT_S, log_every: int = 1, plan=None, options=None, preview: str = "full",
            **option_values) -> Run:
    """The receding-horizon controller in closed loop (``ems simulate --strategy mpc``).

    Every control step (1 s) it solves a QP over the next ``horizon_s`` of the duty's preview (OSQP,
    ``ems.mpc.qp``), applies the first step at the plant step and repeats; its terminal cost pulls the SOC
    towards the offline optimum's (the DP-seeded NLP, solved first on the duty as planned).

    Parameters
    ----------
    vehicle : sim.cases.params.Vehicle
        A vehicle with a battery.
    duty : sim.cases.duties.Duty
        The duty as planned: the preview and the terminal reference are made from it.
    horizon_s : float, optional
        Preview [s] (default 120 s; ``math.inf``: the whole duty, no NLP needed).
    perturb : tuple of str
        Run the duty as it really happens (``perturb``: ``heavier``, ``extra-stop``, ``longer-dwells``)
        while the MPC previews it as planned.
    actual : sim.cases.duties.Duty, optional
        The duty as it really happens, made otherwise (default: ``duty`` with ``perturb``): the MPC previews
        ``duty`` and is run on this one.
    dt_s : float
        Plant step [s].
    log_every : int
        Log every N-th step.
    plan : ems.optimal.nlp.Plan, optional
        An NLP plan already solved on the duty (``optimize(...).plan``), its terminal reference.
    options : ems.mpc.controller.MpcOptions, optional
        Every option at once (then ``option_values`` and ``horizon_s`` must not be given).
    preview : str
        What it knows of the duty ahead (``ems.mpc.levels``): ``"full"`` the duty as planned with the optimal
        SOC trajectory, ``"schedule"`` the list of moves only, ``"none"`` nothing but what it has metered.
    **option_values
        ``ems.mpc.controller.MpcOptions`` fields: ``block_s`` [s] (the shortest engine run), ``min_on_s``
        [s], ``tracking_pp`` [pp], ``soc_end`` [1], ``control_dt_s`` [s], ...; each checked against its range.

    Returns
    -------
    Run
        With ``run.mpc``: QPs solved (``mpc_steps``), ``mpc_fallbacks`` (seconds handed to the
        battery-preferred rule), ``qp_median_ms`` and ``qp_p99_ms`` [ms].

    Raises
    ------
    ems.optimal.nlp.NlpError
        The terminal reference's NLP and its DP found no plan.

    Examples
    --------
    >>> import math, ems
    >>> vehicle = ems.load_vehicle("cases/vehicles/hybrid744.toml")
    >>> duty = ems.duty_from_dict({"name": "hop", "track": {"grade": [[0, 0]], "speed_limit": [[0, 30]]},
    ...                            "start": {}, "move": [{"to_m": 600.0, "hauled_t": 300.0, "wagons": 6}]})
    >>> run = ems.run_mpc(vehicle, duty, horizon_s=math.inf)
    >>> run.completed, run.mpc["mpc_fallbacks"]
    (True, 0)
    """
    from ems.mpc.controller import MpcOptions, mpc_for
    from sim.simulator import simulate as run
    _need_battery(vehicle, "the MPC splits the power between engine and battery")
    if options is None:
        opts = registry.check_options("mpc", option_values, vehicle)
        known = {f.name for f in dataclasses.fields(MpcOptions)}
        assert set(opts) <= known - {"horizon_s"}  # the MPC's ranges name its options
        if horizon_s is not None:
            if not (horizon_s > 0 and not math.isnan(horizon_s)):
                raise ValueError(f"horizon_s must be > 0 s, got {horizon_s!r}")
            opts["horizon_s"] = horizon_s
        options = MpcOptions(**opts)
    elif option_values or horizon_s is not None:
        raise ValueError("run_mpc: give the options either as MpcOptions or one by one, not both")
    controller = mpc_for(vehicle, duty, options, sim_dt_s=dt_s, plan=plan, preview=preview)
    actual = _perturbed(duty if actual is None else actual, perturb)
    result = run(vehicle, actual, controller, dt_s=dt_s, log_every=log_every)
    return Run(result, mpc=controller.report())


def _check_soc_end(vehicle, soc_end):
    bat = vehicle.battery
    if soc_end is not None and not bat.soc_min <= soc_end <= bat.soc_max:
        raise ValueError(f"soc_end must be in the SOC window of {vehicle.name!r} [{bat.soc_min:g}, "
                         f"{bat.soc_max:g}], got {soc_end:g}")


def optimize(vehicle, duty, method: str = "nlp", *, dt_s: float = 1.0, soc_end: float | None = None,
             start_cost_kg: float | None = None, min_on_s: float = 0.0, min_off_s: float = 0.0,
             soc_points: int = 601, levels: int = 51, grid_tolerance: bool = True, rules: bool = False,
             sim_dt_s: float = PLANT_DT_S, log_every: int = 1, objective: str = "fuel", wear_weight: float = 1.0,
             wear_scale: float | None = None, depot_charge: bool = False, economics="default") -> Optimum:
    """The optimal engine/battery split of a duty known in advance, replayed in the simulator
    (``ems optimize``).

    The split is planned over ``dt_s`` intervals for the trajectory the train control drives in the
    battery-preferred run, with the simulator's own equations, then run by a plan follower at the plant
    step and checked against its plan (a warning beyond 1 %). It minimises the fuel, or the running cost of
    the shift (``objective="cost"``, ``ems.optimal.objective``).

    Parameters
    ----------
    vehicle : sim.cases.params.Vehicle
        A vehicle with a battery.
    duty : sim.cases.duties.Duty
        The duty, known in advance.
    method : {"nlp", "dp"}
        ``nlp``: engine on/off from a DP on 2-s intervals, then one fixed-sequence NLP (CasADi, IPOPT) with
        continuous powers, the exact SOC dynamics and the engine's ramp (``ems.optimal.nlp``); if IPOPT fails,
        the DP's own plan (``plan.fallback``). ``dp``: dynamic programming over SOC and engine state
        (``ems.optimal.dp``), its grid refined until two grids agree within 0.3 % (``grid_tolerance``).
    dt_s : float
        Decision interval [s] (a whole number of plant steps, at most a minute).
    soc_end : float, optional
        Terminal SOC [1] (default: the start SOC).
    start_cost_kg : float, optional
        Fuel of an engine start [kg] (default: calibrated on the simulator's start, about 5 g).
    min_on_s, min_off_s : float
        nlp: shortest engine run and stop [s].
    soc_points, levels : int
        The DP's SOC grid points and engine power levels (also the NLP's sequence DP).
    grid_tolerance : bool
        dp: refine the SOC grid for the grid tolerance [kg] (``plan.grid_tolerance_kg``).
    rules : bool
        nlp: also run the hybrid rules on the duty and give the plan's saving against each (the
        ``rules`` key of ``ems optimize --json``).
    sim_dt_s : float
        The replay's plant step [s].
    log_every : int
        The replay's logging.
    objective : {"fuel", "cost"}
        What the plan minimises: the fuel, or the fuel plus the engine's maintenance and the battery's
        weighted cycle wear at ``economics``' prices, in kg of fuel (``ems.optimal.objective``).
    wear_weight : float
        cost: the weight of the battery's wear [-] (1: at its price; 0: free; more: its life valued above
        its price, the trade-off between fuel and battery life).
    wear_scale : float, optional
        cost: the wear proxy's scale [-] (``ems.optimal.objective``); None: calibrated on the fuel optimum
        of the same duty and method, solved and replayed first (its figures under ``fuel_optimum``).
    depot_charge : bool
        The shift ends at a depot whose charger (``economics``' ``[depot]``) brings the battery back to its start
        SOC from the grid (``ems.depot``): the plan may end anywhere down to the window's bottom, the grid's
        energy priced at the electricity's price with its CO2 for the cost objective and free for the fuel
        objective (``ems.optimal.objective.DepotTerminal``); the replay is priced with its depot charge.
    economics : str or pathlib.Path or sim.cases.economics.Economics or None
        The prices of the cost objective and of the replay's cost keys ("default": the shipped
        ``cases/economics/cz_2024.toml``; None: no cost keys, and only the fuel objective).

    Returns
    -------
    Optimum
        ``plan`` (interval by interval), ``fuel_kg`` [kg] (the optimiser's figure), ``fuel_soc_corrected_kg``
        [kg], ``replay`` (a ``Run``), ``to_dict()`` (``ems optimize --json``'s object), ``to_pandas()`` (the
        plan).

    Raises
    ------
    ems.optimal.nlp.NlpError, ems.optimal.dp.DpError
        No plan (the duty cannot be done within the battery's and the engine's limits).

    Examples
    --------
    >>> import ems
    >>> vehicle = ems.load_vehicle("cases/vehicles/hybrid744.toml")
    >>> duty = ems.load_duty("examples/short_duty.toml")                # 4 minutes, 8 wagons, 600 m
    >>> best = ems.optimize(vehicle, duty, method="nlp")
    >>> best.plan.status, best.fuel_kg < ems.simulate(vehicle, duty, "battery-preferred").fuel_soc_corrected_kg
    ('Solve_Succeeded', True)
    """
    from ems.optimal.objective import objective as make_objective
    if method not in ("nlp", "dp"):
        raise ValueError(f"method must be 'nlp' or 'dp' (the bound: lower_bound()), got {method!r}")
    _need_battery(vehicle, "there is no engine/battery split to optimise")
    _check_soc_end(vehicle, soc_end)
    from ems.optimal.objective import depot_terminal
    econ = None if economics is None else _economics(economics)
    priced = make_objective(objective, vehicle, econ, wear_weight, wear_scale or 1.0)   # a wrong input: said now
    if depot_charge and soc_end is not None:
        raise ValueError("depot_charge: the plan chooses its end SOC (the depot charges it back); give no soc_end")
    depot = (lambda obj: depot_terminal(vehicle, econ, obj)) if depot_charge else (lambda obj: None)
    depot(priced)                                            # no [depot] in the economics file: said now
    solve = _nlp_optimum if method == "nlp" else _dp_optimum
    kw = dict(dt_s=dt_s, soc_end=soc_end, start_cost_kg=start_cost_kg, min_on_s=min_on_s, min_off_s=min_off_s,
              soc_points=soc_points, levels=levels, grid_tolerance=grid_tolerance, sim_dt_s=sim_dt_s)
    fuel_best = None
    if objective == "cost" and wear_scale is None:
        fuel = make_objective("fuel", vehicle)
        fuel_best = solve(vehicle, duty, rules=False, log_every=log_every, priced=fuel, depot=depot(fuel),
                          **kw).with_economics(econ)
        wear_scale = fuel_best.calibrated_wear_scale()
        priced = make_objective(objective, vehicle, econ, wear_weight, wear_scale)
    best = solve(vehicle, duty, rules=rules, log_every=log_every, priced=priced, depot=depot(priced), **kw)
    best = best if econ is None else best.with_economics(econ)
    return best if fuel_best is None else best.against(fuel_best)


def _nlp_optimum(vehicle, duty, *, dt_s, soc_end, start_cost_kg, min_on_s, min_off_s, soc_points, levels,
                 grid_tolerance, rules, sim_dt_s, log_every, priced, depot) -> Optimum:
    """``optimize``'s NLP: plan, replay and report."""
    from ems.checks import replay_warning
    from ems.optimal.dp import DpOptions
    from ems.optimal.nlp import NlpOptions
    from ems.optimal.optimize import compare_with_rules, plan_and_replay
    from ems.optimal.recharge import at_soc
    opts = NlpOptions(soc_end=soc_end, start_cost_kg=start_cost_kg, min_on_s=min_on_s, min_off_s=min_off_s,
                      dp=DpOptions(soc_points=soc_points, levels=levels, grid_tolerance=False), objective=priced,
                      depot=depot)
    plan, result, report = plan_and_replay(vehicle, duty, dt_s=dt_s, sim_dt_s=sim_dt_s, opts=opts,
                                           log_every=log_every)
    warning = replay_warning(plan.fuel_kg, report.get("replay_error_start_soc_pct"))
    replay = Run(result, plan=dict(report), warnings=[warning] if warning else [])
    report["warnings"] = [warning] if warning else []
    if rules:
        report["rules"] = compare_with_rules(vehicle, duty, plan.fuel_kg, sim_dt_s=sim_dt_s)
    report.update({"vehicle": vehicle.name, "duty": duty.name, "method": "nlp"})
    report.update(_objective_keys(priced, plan, vehicle, depot))
    at_start = plan.fuel_kg if depot is not None else plan.fuel_kg + at_soc(
        vehicle, float(plan.soc[-1]), engine_on=bool(plan.on[-1] > 0.5), dt_s=sim_dt_s).kg
    return Optimum("nlp", plan, replay, report, at_start)


def _dp_optimum(vehicle, duty, *, dt_s, soc_end, start_cost_kg, soc_points, levels, grid_tolerance, sim_dt_s,
                log_every, priced, depot, **_nlp_only) -> Optimum:
    """``optimize``'s DP: plan, replay and report."""
    from ems.checks import replay_warning
    from ems.optimal.demand import reference_demand
    from ems.optimal.dp import DpOptions, solve
    from ems.optimal.plan_follower import PlanFollower, replay_report
    from sim.simulator import simulate as run
    demand = reference_demand(vehicle, duty, dt_s, sim_dt_s=sim_dt_s)
    plan = solve(vehicle, demand, DpOptions(soc_points=soc_points, levels=levels, start_cost_kg=start_cost_kg,
                                             soc_end=soc_end, grid_tolerance=grid_tolerance, objective=priced,
                                             depot=depot))
    follower = PlanFollower.from_plan(plan, vehicle, name="dp", depot_charge=float(depot is not None))
    result = run(vehicle, duty, follower, dt_s=sim_dt_s, log_every=log_every)
    rep = replay_report(plan, result)
    warning = replay_warning(plan.fuel_soc_corrected_kg, rep["replay_error_start_soc_pct"])
    report = {"method": "dp", "fuel_kg": plan.fuel_kg, "fuel_soc_corrected_kg": plan.fuel_soc_corrected_kg,
              "soc_end": float(plan.soc[-1]), "engine_starts": plan.starts, "solve_s": plan.solve_s,
              "grid": plan.grid, "replay_fuel_kg": rep["replay_fuel_kg"],
              "replay_completed": rep["replay_completed"], "grid_tolerance_kg": plan.grid_tolerance_kg,
              "start_cost_kg": plan.start_cost_kg, "replay_error_pct": rep["replay_error_pct"],
              "replay_error_start_soc_pct": rep["replay_error_start_soc_pct"],
              "warnings": [warning] if warning else [], "vehicle": vehicle.name, "duty": duty.name}
    report.update(_objective_keys(priced, plan, vehicle, depot))
    return Optimum("dp", plan, Run(result, warnings=report["warnings"]), report, plan.fuel_soc_corrected_kg)


def _objective_keys(priced, plan, vehicle, depot) -> dict:
    """What the plan minimised (``ems.optimal.objective``), its figure [kg of fuel], the cycle wear its SOC
    path has by the optimisers' proxy (the replay's rainflow figure is ``battery_cycle_wear_share``) and, with a
    depot charge, the grid energy the plan leaves to the depot [kWh]."""
    from ems.optimal.objective import proxy_wear_share
    out = priced.to_dict()
    out["objective_kg"] = plan.objective_kg
    out["plan_wear_share_proxy"] = proxy_wear_share(vehicle, plan.soc, plan.dt_s)
    out["depot_charge"] = depot is not None
    if depot is not None:
        out["plan_depot_grid_kWh"] = float(depot.curve.at(plan.soc[-1])) / 3.6e6
    return out


def wear_front(vehicle, duty, weights, method: str = "nlp", *, economics="default", **options) -> WearFront:
    """The trade-off between fuel and battery life on a duty (``ems optimize --wear-front``,
    ``ems.studies.wear_front``): its fuel optimum, then its cost optimum at each wear weight of ``weights``,
    each replayed and priced.

    Parameters
    ----------
    vehicle, duty, method
        As for ``optimize``.
    weights : sequence of float
        The wear weights [-] (each >= 0; 1: the battery at the economics file's price).
    economics : str or pathlib.Path or sim.cases.economics.Economics
        The prices ("default": the shipped ``cases/economics/cz_2024.toml``).
    **options
        ``optimize``'s other options (``dt_s``, ``soc_points``, ``levels``, ``soc_end``, ...).

    Returns
    -------
    WearFront
        ``rows`` (the fuel optimum first, then a row per weight: replayed fuel [kg], rainflow cycle wear [-],
        battery life [years], cost of a shift [EUR], ...), ``to_dict()``, ``to_pandas()``, ``write(out)`` (the
        figure).

    Examples
    --------
    >>> import ems
    >>> vehicle = ems.load_vehicle("cases/vehicles/hybrid744.toml")
    >>> duty = ems.load_duty("examples/short_duty.toml")                # 4 minutes, 8 wagons, 600 m
    >>> front = ems.wear_front(vehicle, duty, [1, 8], method="dp", soc_points=201, grid_tolerance=False)
    >>> [r["label"] for r in front.rows]
    ['fuel optimum', 'w = 1', 'w = 8']
    """
    from ems.studies.wear_front import mark_dominated, point
    weights = [float(w) for w in weights]
    if not weights:
        raise ValueError("wear_front: give at least one wear weight")
    econ = _economics(economics)
    fuel_best = optimize(vehicle, duty, method, economics=econ, **options)
    scale = fuel_best.calibrated_wear_scale()
    rows = [point("fuel optimum", None, fuel_best)]
    for w in weights:
        best = optimize(vehicle, duty, method, objective="cost", wear_weight=w, wear_scale=scale, economics=econ,
                        **options)
        rows.append(point(f"w = {w:g}", w, best))
    return WearFront({"vehicle": vehicle.name, "duty": duty.name, "method": method, "objective": "cost",
                      "wear_proxy_scale": scale, "economics": econ.path, "rows": mark_dominated(rows)})


def lower_bound(vehicle, duty, *, sim_dt_s: float = PLANT_DT_S) -> LowerBound:
    """The lower bound of the duty's reference trajectory: the least fuel any engine/battery split of the
    trajectory the optimisers plan for (the battery-preferred run's) can burn to the duty's end, ending at
    the start SOC (``ems optimize --method bound``).

    A Lagrangian dual over every plant step (stored energy priced at a price found by bisection), with the
    engine's on/off exact per step and the generator set's least steady fuel at any speed
    (``ems.optimal.bound``). Not certified: it assumes a quasi-static generator set (``not_proved``).

    Parameters
    ----------
    vehicle : sim.cases.params.Vehicle
        A vehicle with a battery.
    duty : sim.cases.duties.Duty
    sim_dt_s : float
        The reference run's plant step [s].

    Returns
    -------
    LowerBound
        ``fuel_kg`` [kg], ``bound`` (status, solve time [s], price of stored energy [kg/kWh]), ``to_dict()``.

    Examples
    --------
    >>> import ems
    >>> vehicle = ems.load_vehicle("cases/vehicles/hybrid744.toml")
    >>> duty = ems.load_duty("examples/short_duty.toml")
    >>> bound = ems.lower_bound(vehicle, duty)
    >>> run = ems.simulate(vehicle, duty, "battery-preferred")
    >>> bound.bound.status, bound.fuel_kg < run.fuel_soc_corrected_kg    # no split beats it
    ('optimal', True)
    """
    from ems.optimal.bound import reference_bound
    from ems.optimal.demand import reference_run
    _need_battery(vehicle, "there is no engine/battery split to bound")
    b = reference_bound(reference_run(vehicle, duty, sim_dt_s=sim_dt_s))
    report = {"method": "bound", "lower_bound_kg": b.lower_bound_kg, "status": b.status, "solve_s": b.solve_s,
              "certified": b.certified, "not_proved": list(b.not_proved), "trajectory": b.trajectory,
              "price_kg_per_kWh": b.price_kg_per_kWh, "vehicle": vehicle.name, "duty": duty.name}
    return LowerBound(b, report)


def own_bound(run: Run) -> LowerBound:
    """The bound of a run's own trajectory and end SOC: no split of what that run drove can burn less
    (``own_bound_kg`` of ``ems compare``).

    Parameters
    ----------
    run : Run
        A completed run of a vehicle with a battery, logged at every step (``log_every=1``).

    Returns
    -------
    LowerBound

    Examples
    --------
    >>> import ems
    >>> vehicle = ems.load_vehicle("cases/vehicles/hybrid744.toml")
    >>> run = ems.simulate(vehicle, ems.load_duty("examples/short_duty.toml"), "diesel-preferred")
    >>> ems.own_bound(run).fuel_kg < run.fuel_kg                 # no split of its trajectory beats it
    True
    """
    from ems.optimal.bound import run_bound
    b = run_bound(run.result)
    report = {"method": "bound", "lower_bound_kg": b.lower_bound_kg, "status": b.status, "solve_s": b.solve_s,
              "certified": b.certified, "not_proved": list(b.not_proved), "trajectory": b.trajectory,
              "price_kg_per_kWh": b.price_kg_per_kWh, "vehicle": run.summary.vehicle, "duty": run.summary.duty}
    return LowerBound(b, report)


def gap_pct(fuel_kg: float | None, reference_kg: float | None) -> float | None:
    """How far ``fuel_kg`` is above ``reference_kg`` [%], as every gap of ``ems compare`` is taken.

    Parameters
    ----------
    fuel_kg : float or None
        A run's fuel [kg], at the start SOC when runs are compared.
    reference_kg : float or None
        The reference [kg]: the lower bound, the DP's optimum.

    Returns
    -------
    float or None
        ``100 (fuel_kg / reference_kg - 1)`` [%]; None if either is missing or the reference is not positive.

    Examples
    --------
    >>> import ems
    >>> round(ems.gap_pct(10.5, 10.0), 9), ems.gap_pct(10.5, None)
    (5.0, None)
    """
    from ems.studies.compare import gap_pct as gap
    return gap(fuel_kg, reference_kg)


def compare(vehicle: str = "cases/vehicles/hybrid744.toml", duties=("cases/duties/duty5.toml",),
            strategies=None, *, baseline: str = "cases/vehicles/loco744.toml", out=None, dt_s: float = PLANT_DT_S,
            step_s: float = 1.0, workers: int | None = None, progress: bool = True, economics="default",
            tune_on=None, options=None, perturb: tuple = ()) -> Comparison:
    """Every strategy against the optimum, duty by duty (``ems compare``), in parallel on the machine's cores.

    Parameters
    ----------
    vehicle : str or pathlib.Path
        The hybrid vehicle's case file (the runs are made in worker processes, which read the files).
    duties : sequence of str or pathlib.Path
        Duty case files.
    strategies : sequence of str, optional
        Default all (``strategies()``): the rules, ``mpc``, ``nlp``, ``dp`` and ``bound``.
    baseline : str or pathlib.Path
        The vehicle of ``conventional`` (the diesel 744).
    out : str or pathlib.Path, optional
        Write the report there (``report.md``, ``report.html``, ``results.csv``, ``results.json``,
        ``figures/``); default: write nothing (``Comparison.write`` does it later).
    dt_s : float
        Plant step [s].
    step_s : float
        Decision interval of the NLP and the DP, control step of the MPC [s].
    workers : int, optional
        Processes (default: every core).
    progress : bool
        A progress bar on stderr.
    economics : str or pathlib.Path or None
        The economics file of the cost keys and the payback (``ems.economics``; "default": the shipped
        ``cases/economics/cz_2024.toml``); None: no costs.
    tune_on : sequence of str or pathlib.Path, optional
        Tune the free parameters of the rule-family and MPC strategies on these duties
        (``ems.studies.tuning``) and run ``duties`` with the tuned options; the caller leaves the tuning duties
        out of ``duties``.
    options : dict, optional
        ``{strategy: {option: value}}`` for the rule-family strategies and the MPC's (SI units; an MPC's
        checked against its ranges, ``ems.registry.check_options``); tuned ones override them.
    perturb : tuple of str
        Also run every duty as it really happens (``perturb``: ``heavier``, ``extra-stop``, ``longer-dwells``,
        applied in turn): every strategy runs the perturbed duty, the MPC previewing it as planned, the plans
        and the bound solved on it as run (the hindsight yardstick); each such duty and its rows carry
        ``perturbation`` (``ems.studies.compare``).

    Returns
    -------
    Comparison
        ``to_pandas()``: one row per duty and strategy (fuel [kg], fuel at the start SOC [kg], gap to the
        bound and to the DP [%], ...); ``summary``; ``to_dict()`` (``ems compare --json``'s object).

    Examples
    --------
    >>> import ems
    >>> c = ems.compare("cases/vehicles/hybrid744.toml", ["examples/short_duty.toml"],
    ...                 ["battery-preferred", "bound"], workers=1, progress=False)
    >>> gaps = c.to_pandas().set_index("strategy")["gap_bound_pct"]       # [%]
    >>> float(gaps["bound"]), bool(gaps["battery-preferred"] > 0)
    (0.0, True)
    """
    from ems.studies.compare import STRATEGIES, Setup, parse_strategies
    from ems.studies.compare import compare as run_compare
    names = STRATEGIES if strategies is None else parse_strategies(",".join(strategies))
    perturb = (perturb,) if isinstance(perturb, str) else tuple(perturb)
    _check_compare_input(vehicle, duties, options, perturb)
    tuned = {}
    if tune_on:
        from ems.studies.tuning import tune
        tuned = tune(str(vehicle), str(baseline), [str(d) for d in dict.fromkeys(tune_on)], names, dt_s=dt_s,
                     step_s=step_s, workers=workers, progress=progress)
    chosen = {**(options or {}), **{s: t["options"] for s, t in tuned.items()}}
    setup = Setup(str(vehicle), str(baseline), dt_s=dt_s, step_s=step_s, options=chosen, perturb=perturb)
    table = run_compare(setup, [str(d) for d in dict.fromkeys(duties)], names, workers=workers, progress=progress)
    if tuned:
        table["tuning"] = tuned
    if economics is not None:
        _add_costs(table, economics, vehicle, baseline)
    comparison = Comparison(table)
    if out is not None:
        comparison.write(out)
    return comparison


def _check_compare_input(vehicle, duties, options, perturbations):
    """Before any run: the MPC strategies' options against their ranges, and every duty perturbable as
    asked (a speed trace has no dwells to lengthen nor a stop to add); a ValueError naming it otherwise."""
    mpc_options = {s: o for s, o in (options or {}).items() if registry.get(s).family == "mpc"}
    if mpc_options:
        v = load_vehicle(vehicle)
        for s, o in mpc_options.items():
            registry.check_options(s, o, v)
    for d in duties if perturbations else ():
        perturb(load_duty(d), *perturbations)


def _add_costs(table, economics, vehicle, baseline):
    """Every row's cost per shift and per year, and the hybrid rows' payback against the diesel
    (``ems.economics.add_costs``) at the prices of ``economics`` ("default": the shipped file)."""
    from ems.economics import add_costs
    from ems.studies.compare import ON_BASELINE
    from sim.cases.vehicles import load_vehicle as load
    add_costs(table, _economics(economics), load(vehicle), load(baseline), on_baseline=ON_BASELINE)


def reproduce(cases="cases", out=None, *, dt_s: float = PLANT_DT_S, workers: int | None = None,
              sensitivity: bool = True, progress: bool = True) -> Reproduction:
    """The paper's study (``ems reproduce``): the diesel 744 and the hybrid's two rules on the eight duties,
    with the paper's readings (``ems.studies.choices``), beside the paper's figures.

    Parameters
    ----------
    cases : str or pathlib.Path
        A case folder with ``vehicles/`` (``loco744.toml``, ``hybrid744.toml``) and ``duties/``.
    out : str or pathlib.Path, optional
        Write ``report.md``, ``runs.csv``, ``results.json`` and the figures there.
    dt_s : float
        Plant step [s].
    workers : int, optional
        Processes (default: every core).
    sensitivity : bool
        Also run the study once per modelling choice with that choice replaced (184 runs in all, against
        24).
    progress : bool
        A progress bar on stderr.

    Returns
    -------
    Reproduction
        ``to_pandas()``: the runs (fuel [kg], saving [%], ...); ``paper_to_pandas()``; ``to_dict()``.

    Examples
    --------
    >>> import ems
    >>> study = ems.reproduce("cases", "out/paper", sensitivity=False)           # doctest: +SKIP
    >>> study.to_dict()["mean_saving_pct"]                                       # doctest: +SKIP
    {'diesel-preferred': 29.5..., 'battery-preferred': 46.2...}
    """
    from pathlib import Path

    from ems.studies.reproduce import reproduce as run_study
    cases = Path(cases)
    if not (cases / "vehicles").is_dir() or not (cases / "duties").is_dir():
        raise ValueError(f"{cases} has no vehicles/ and duties/ folders")
    return Reproduction(run_study(cases, None if out is None else Path(out), dt_s=dt_s, workers=workers,
                                  progress=progress, sensitivity=sensitivity))


def sweep(vehicle, duties, sets, out, *, strategies=("diesel-preferred", "battery-preferred"), bound: bool = True,
          dt_s: float = PLANT_DT_S, step_s: float = 1.0, executor: str = "local", scheduler: str | None = None,
          workers: int | None = None, progress: bool = True, objective: str = "fuel",
          economics="default") -> Sweep:
    """The sizing study (``ems sweep``): every combination of the ``sets`` axes, on every duty, with the
    rules and the lower bound; resumed from ``out`` where a run is already there. With ``objective="cost"``,
    the sizes are also ranked by their cost of ownership per year (``ems.studies.sweep_cost``).

    Parameters
    ----------
    vehicle : str or pathlib.Path
        The base hybrid vehicle's case file.
    duties : sequence of str or pathlib.Path
        Duty case files.
    sets : dict or sequence of str
        The axes: ``{"battery.capacity_kWh": [100, 200, 300]}`` (installed energy [kWh], met by parallel
        strings), any numeric field of the vehicle file by its dotted path with its values in the file's
        unit, ``engine_file.<field>`` of the engine file, ``"engine": [files]``; or the command line's
        ``"PATH=start:stop:step"`` strings.
    out : str or pathlib.Path
        The sweep's folder (``results.csv`` journal, ``results.parquet``, figures).
    strategies : sequence of str
        Rule strategies of the hybrid (``ems compare`` gives the conventional one).
    bound : bool
        Also the lower bound of each scenario and duty.
    dt_s, step_s : float
        Plant step and the bound's decision interval [s].
    executor : {"local", "dask"}
        Local processes, or a Dask cluster at ``scheduler`` (``tcp://host:8786``).
    workers : int, optional
        Processes.
    progress : bool
        A progress bar on stderr.
    objective : {"fuel", "cost"}
        ``"fuel"``: fuel at the start SOC [kg] and the gap to the bound [%]. ``"cost"``: also every run's cost
        keys as one shift and a year of them (``ems.economics.shift_costs``: fuel, electricity, maintenance,
        CO2 and battery wear [EUR], battery life [years]) and per scenario and strategy the cost of
        ownership per year [EUR/year]: the annuity of the battery, engine and generator at the economics
        file's prices over its service life at its discount rate, plus the running cost per year (operating
        cost and the annuity of the battery's replacements), with the duties as equal shares of the year.
    economics : str or pathlib.Path or sim.cases.economics.Economics
        ``objective="cost"``: the prices (``"default"``: the shipped ``cases/economics/cz_2024.toml``);
        not read for ``"fuel"``.

    Returns
    -------
    Sweep
        ``to_pandas()``: a row per scenario, duty and strategy; ``totals()``; ``to_dict()``; with the cost
        objective also ``cost_of_ownership`` (``ownership_to_pandas()``), ``cost_optimal`` and ``pareto``.

    Examples
    --------
    Three battery sizes on duty 5 (``examples/battery_sweep.py`` draws them):

    >>> import ems
    >>> s = ems.sweep("cases/vehicles/hybrid744.toml", ["cases/duties/duty5.toml"],
    ...               {"battery.capacity_kWh": [100, 200, 300]}, "out/sweep")       # doctest: +SKIP
    >>> s.to_pandas().pivot_table(index="installed_kWh", columns="strategy",
    ...                           values="fuel_soc_corrected_kg")                    # doctest: +SKIP
    """
    from ems.studies.compare import parse_strategies
    from ems.studies.sweep import sweep as run_sweep
    if isinstance(sets, dict):
        sets = [f"{path}={','.join(str(v) for v in values)}" for path, values in sets.items()]
    names = parse_strategies(",".join(strategies))
    econ = _economics(economics) if objective == "cost" else None
    return Sweep(run_sweep(str(vehicle), [str(d) for d in duties], list(sets), out, strategies=names, bound=bound,
                           dt_s=dt_s, step_s=step_s, executor=executor, scheduler=scheduler, workers=workers,
                           progress=progress, objective=objective, economics=econ))
