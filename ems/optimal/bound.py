"""A lower bound on the fuel of any split of one run's trajectory: a Lagrangian dual, step by step.

The data are the run's (``ems.optimal.bound_demand``): at every plant step ``k`` (``dt``, 0.1 s) the traction
power ``d_k`` and the aux ``a_k`` every split of that trajectory must at least supply, and the compressor
energy it needs. A split chooses at every step whether the engine runs (``u_k``) and the generator set's DC
power ``P_k``; the battery takes the rest, ``b_k = d_k + a_k + cool_k - P_k (+ dissipation)``, and the stored
energy must end where the run's ends: ``sum_k i(b_k) dt = E_0 - E_end``, ``i`` the internal power.

Relaxing that to "at most the run's stored energy", pricing it at ``lambda >= 0`` [kg/J] and dropping the
SOC window gives, for every ``lambda >= 0``,

    L(lambda) = min over u, P of sum_k [fuel_k + lambda i_k dt] - lambda (E_0 - E_end) <= fuel of every split

(weak duality: every split that ends at ``E_end`` is feasible for the inner minimum and adds nothing; the
estimates below are lower ones, which is what a non-negative price needs). The
inner minimum separates into steps, but for the engine cooling, which the plant takes from the PREVIOUS
step's engine state (``sim.sources.aux_demand``), and the engine controller's power ramp after a start: a
recursion over the engine's state (off; on in its j-th step since a start; on beyond the ramp) carries
both (``_ramp_states``). ``lower_bound`` maximises ``L`` over ``lambda`` (it is concave; bisection on its
subgradient, the stored energy used minus the run's) and returns the largest value found: each value is a
bound by itself.

What each term rests on:

* fuel: a running step burns at least ``F(P)``, the convex envelope of the generator set's least steady fuel
  for its DC output at any speed (``ems.optimal.envelopes``, proved for the sampled map); an idling engine
  burns ``F(0)``, the least no-load fuel; a stopped one nothing;
* battery: with current ``I`` the stored energy falls by ``U_oc I dt = (b + R I^2) dt`` (eqs. 11-12), and
  ``|I|`` for a terminal power is largest at the least open-circuit voltage, so ``i(b) >= l(b)``, the
  internal power at the largest open-circuit voltage ``U`` (exact, no tangents); ``b`` is within the largest
  discharge and charge powers of any SOC (``_Battery``: at the largest open-circuit voltage and rated
  current); a surplus beyond the charge limit goes to the resistor or the brakes at no cost;
* cooling: the fan draws ``fan_min + (fan_max - fan_min) clip(P_eng / P_rated, 0, 1)`` after a running step,
  with ``P_eng >= P`` in a quasi-static step: the constant part enters the next step's bus exactly (the
  recursion's state), the load part ``c1 P`` at least at the least slope ``l'`` of the next step's range;
* compressor: its least energy enters some step's bus, at least at the least slope of ``l``;
* the ramp: a start leaves the ramped request at zero (``sim.sources.genset_step``), so in the j-th step
  after it the request is at most ``j ramp_up dt`` and the DC power, in a quasi-static step, at most the
  request;
* the SOC window, the SOC-dependent power limits and the spin-up's fuel, minimum on- and off-times, the tm
  fans' braking share: dropped, which only lowers the bound.

Where it is loose: it cannot see the SOC, so the battery loses as little as at its largest open-circuit
voltage and gives as much as at full charge (1.14 MW for the 744's pack). A run at 70 % SOC loses more
(1.6 kWh more than ``l`` on the DP's plan of duty 1) and gets 0.98 MW, so that the DP runs its engine near
the top, where a kWh costs a quarter more, at duty 1's 1.3-MW peaks: its figure is 7 % above the bound
there, 2 % on duty 5.

Not proved: the QUASI-STATIC generator set. A step in which the rotor slows gives the generator kinetic
energy beyond what the engine delivers, so its fuel may lie below the steady curve; the rotor holds at
most ``J (omega_max^2 - omega_idle^2) / 2`` (188 kJ, about 12 g of fuel for the 744's C15), which it got
from fuel when it sped up, but the bound does not prove that the trade never pays. So the figure is called
a lower bound, not certified (``Bound.certified`` is False and ``Bound.not_proved`` says why).
"""
from __future__ import annotations

import copy
import time
from dataclasses import dataclass, field

import numpy as np

from ems.optimal.bound_demand import BoundDemand, bound_demand
from ems.optimal.envelopes import fuel_lines
from sim import xp_numpy
from sim.backend import on
from sim.components import battery as bat_eq
from sim.components import bus as bus_eq
from sim.numba_cache import cached_njit
from sim.state import E_AUX_UNSERVED

battery_power_W = on(bus_eq.battery_power_W, xp_numpy)   # the bus, ``sim.components.bus``

NOT_PROVED = ("quasi-static generator set: the rotor's kinetic energy (at most J (w_max^2 - w_idle^2) / 2) may "
              "lower a slowing step's fuel below the steady curve",)
BISECTIONS = 40

jit = cached_njit()


class BoundError(RuntimeError):
    def __init__(self, status, message):
        self.status = status
        super().__init__(f"bound: {status}: {message}")


@dataclass
class Bound:
    lower_bound_kg: float
    status: str
    solve_s: float
    trajectory: str = ""
    soc_end: float = float("nan")
    price_kg_per_kWh: float = float("nan")   # the stored energy's price at the best lambda
    gap_J: float = float("nan")              # stored energy used at that lambda minus the run's (0 at the optimum)
    certified: bool = False
    not_proved: tuple = field(default=NOT_PROVED)


class _Battery:
    """``l(b)`` and its slope at the largest open-circuit voltage; the terminal power range of any SOC.

    With ``soc_range = (lo, hi)``: the same for the SOCs in that range only (``ems.optimal.soc_bound``): the
    largest open-circuit voltage in the range (the curve is piecewise linear: at an end or a knot), and the
    limits of ``power_limits_W`` with their derating factors at their most permissive in the range."""

    def __init__(self, bat, soc_range=None):
        socs = np.asarray(bat.ocv_soc, dtype=float)
        k_ch = k_dis = 1.0
        if soc_range is not None:
            lo, hi = soc_range
            socs = np.union1d(socs[(socs > lo) & (socs < hi)], [lo, hi])
            k_ch = float(np.clip((bat.soc_max - lo) / max(bat.soc_max - bat.soc_derate_charge, 1e-9), 0.0, 1.0))
            k_dis = float(np.clip((hi - bat.soc_min) / max(bat.soc_derate_discharge - bat.soc_min, 1e-9), 0.0, 1.0))
        ocv = on(bat_eq.open_circuit_V, xp_numpy)(socs, bat)
        self.bat, self.soc_top = bat, float(socs[int(np.argmax(ocv))])   # where the OCV is largest
        self._current = on(bat_eq.current_A, xp_numpy)
        self.u = float(np.max(ocv))
        self.r = float(on(bat_eq.resistance_ohm, xp_numpy)(bat))
        i_ch = bat.max_charge_current_A
        self.b_lo = -k_ch * (self.u * i_ch + self.r * i_ch * i_ch)
        # power_limits_W: k (u_oc i - r i^2) with k <= 1, i <= the rated current and below u_oc / 2r, where the
        # power rises with i and with u_oc: at most its value at the largest u_oc and current
        i_dis = min(bat.max_discharge_current_A, self.u / (2.0 * self.r))
        self.b_hi = k_dis * (self.u * i_dis - self.r * i_dis * i_dis)

    def internal(self, b):
        """``l(b)`` [W]: the open-circuit voltage times the current (eqs. 11-12) at the largest OCV."""
        return self.u * self._current(b, self.soc_top, self.bat)

    def slope(self, b):
        return self.u / np.sqrt(np.maximum(self.u * self.u - 4.0 * self.r * b, 1e-30))

    def power_for_slope(self, s):
        """The terminal power at which ``l'`` equals ``s`` (> 0)."""
        return (self.u * self.u - (self.u / s) ** 2) / (4.0 * self.r)


def _on_cost(b0, lam, bt, xv, yv, c1s):
    """Least ``F(P) + c1s P + lambda l(b0 - P)`` [kg/s] over ``P`` in [0, P_max] (``F`` piecewise linear and
    convex with vertices ``(xv, yv)``; ``b0``, ``c1s`` arrays), with ``b = b0 - P`` kept within the battery's
    range (a surplus beyond its charge limit is dissipated; a ``P`` that leaves ``b`` above its discharge
    limit is not allowed). Exact: on each piece the function is convex (``lambda >= 0``), least at an end, at
    the kink where ``b`` reaches the charge limit, or where its slope is zero. Returns (cost, P [W], l(b) [W])."""
    best = np.full(b0.shape, np.inf)
    arg_p = np.zeros(b0.shape)
    p_feasible = np.maximum(b0 - bt.b_hi, 0.0)
    for x0, x1, y0, y1 in zip(xv[:-1], xv[1:], yv[:-1], yv[1:], strict=True):
        f_slope = (y1 - y0) / (x1 - x0)
        lo = np.maximum(x0, p_feasible)
        ok = lo <= x1
        cands = [lo, np.full(b0.shape, x1), np.clip(b0 - bt.b_lo, lo, x1)]   # ends, the charge limit's kink
        if lam > 0.0:
            s = np.maximum((f_slope + c1s) / lam, 1e-3)
            cands.append(np.clip(b0 - bt.power_for_slope(s), lo, x1))
        for p in cands:
            cost = y0 + (p - x0) * f_slope + c1s * p + lam * bt.internal(np.maximum(b0 - p, bt.b_lo))
            better = ok & (cost < best)
            best = np.where(better, cost, best)
            arg_p = np.where(better, p, arg_p)
    return best, arg_p, bt.internal(np.maximum(b0 - arg_p, bt.b_lo))


@jit
def _ramp_step(j, c_off_0, c_off_1, c_on_k):
    """One step of ``_ramp_states``' recursion: the least totals ``j`` over the engine's states (0 off, 1 .. m
    on) before the step, the step's costs (off after off, off after on, on in each on-state). Returns (the
    totals after the step, the best predecessor of off, of the last on-state)."""
    m = len(c_on_k)
    nj = np.empty(m + 1)
    on_best, on_arg = np.inf, 1
    for s in range(1, m + 1):
        if j[s] < on_best:
            on_best, on_arg = j[s], s
    a, b = j[0] + c_off_0, on_best + c_off_1
    nj[0] = a if a <= b else b
    back0 = 0 if a <= b else on_arg
    nj[1] = j[0] + c_on_k[0]
    for s in range(2, m):
        nj[s] = j[s - 1] + c_on_k[s - 1]
    a, b = j[m - 1], j[m]
    nj[m] = (a if a <= b else b) + c_on_k[m - 1]
    back1 = m - 1 if a <= b else m
    return nj, back0, back1


@jit
def _ramp_states(c_off, c_on):
    """Least total over engine-state sequences: the engine off, or on in its ``j``-th step since a start
    (``j = 1 .. T``, the power ramp's cap), or on beyond the ramp (``T + 1``). Per-step costs: ``c_off[k,
    prev]`` (prev: the engine's state in step k - 1), ``c_on[k, j - 1]`` for the state ``j`` (step 1 has the
    engine off before it, the others on). Returns (total, state per step: 0 off, j on)."""
    n, m = c_on.shape           # m = T + 1 on-states
    j = np.full(m + 1, np.inf)
    j[0] = 0.0                  # before the first step: off (a start at step 0 is state 1)
    back = np.zeros((n, 2), dtype=np.int64)   # the best predecessor of off and of the last on-state
    for k in range(n):
        j, b0, b1 = _ramp_step(j, c_off[k, 0], c_off[k, 1], c_on[k])
        back[k, 0], back[k, 1] = b0, b1
    state = np.zeros(n, dtype=np.int64)
    s = int(np.argmin(j))
    total = j[s]
    for k in range(n - 1, -1, -1):
        state[k] = s
        if s == 0:
            s = back[k, 0]
        elif s == 1:
            s = 0
        elif s < m:
            s = s - 1
        else:
            s = back[k, 1]
    return total, state


@jit
def ramp_interval_totals(c_off, c_on, m_steps):
    """``_ramp_states``' least total of each interval of ``m_steps`` steps (the last one may be shorter), each
    interval free to start in any engine state and to end in any: a relaxation of the one recursion over all
    steps (every sequence of states of the whole run gives each interval a sequence it minimises over), so
    the totals are at most the whole run's in sum. Returns one total per interval."""
    n, m = c_on.shape
    count = (n + m_steps - 1) // m_steps
    out = np.empty(count)
    for i in range(count):
        j = np.zeros(m + 1)     # any state before the interval's first step, at no cost
        for k in range(i * m_steps, min((i + 1) * m_steps, n)):
            j, _, _ = _ramp_step(j, c_off[k, 0], c_off[k, 1], c_on[k])
        out[i] = np.min(j)
    return out


class _Dual:
    """``L(lambda)`` of one trajectory (module docstring)."""

    def __init__(self, vehicle, dem: BoundDemand):
        aux, eng = vehicle.aux, vehicle.engine
        self.dem, self.dt, self.bt = dem, dem.sim_dt_s, _Battery(vehicle.battery)
        fl = fuel_lines(vehicle, dem.sim_dt_s)
        self.xv, self.yv = _vertices(fl)
        self.c0 = aux.eng_fan_min_W
        self.c1 = (aux.eng_fan_max_W - aux.eng_fan_min_W) / eng.rated_power_W * min(1.0, eng.rated_power_W / fl.p_max_W)
        base = battery_power_W(dem.d_W, dem.a_W, 0.0, 0.0)   # the bus without the engine and its cooling
        short = base - fl.p_max_W - self.bt.b_hi
        if np.any(short > 0.0):
            k = int(np.argmax(short))
            raise BoundError("infeasible", f"at step {k} {dem.trajectory} needs {short[k] / 1e3:.0f} kW more than "
                                           "the engine and the battery can give together")
        self.base = base
        # a power added to a step's bus costs at least l' of the least battery power that step can have, or
        # nothing where that step may be dissipating a surplus (rounded down: steps with equal slopes share work)
        low = base - fl.p_max_W - aux.eng_fan_max_W
        self._low_next = np.concatenate([low[1:], low[-1:]])
        self.slope_next = self._slopes_next(self.bt)
        self.slope_max = float(self.bt.slope(self.bt.b_hi))
        free = aux.compressor_W * self.dt * np.count_nonzero(base - fl.p_max_W - aux.compressor_W < self.bt.b_lo)
        self.compressor_J = max(dem.compressor_J - free, 0.0)
        self.compressor_slope = float(self.bt.slope(self.bt.b_lo - aux.compressor_W))
        self.target_J = (dem.soc0 - dem.soc_end) * vehicle.battery.capacity_J
        # the ramp: in its j-th step after a start the engine controller asks for at most j ramp_up dt
        # (``sim.components.engine_control.ramp_W`` from zero), which caps the DC power; then P_max
        steps = int(np.ceil(fl.p_max_W / (eng.ramp_up_Wps * self.dt)))
        self.caps = np.minimum(np.arange(1, steps + 2) * eng.ramp_up_Wps * self.dt, fl.p_max_W)
        self.caps[-1] = fl.p_max_W

    def _slopes_next(self, bt):
        nxt = self._low_next
        return np.where(nxt < bt.b_lo, 0.0, np.floor(bt.slope(nxt) * 1e2) / 1e2)

    def with_battery(self, bt):
        """The same dual with the battery estimates ``bt`` (a ``_Battery`` of a SOC range) in the per-step
        costs (``step_costs``); the compressor's and the target's terms stay the whole run's."""
        other = copy.copy(self)
        other.bt = bt
        other.slope_next = self._slopes_next(bt)
        other.slope_max = float(bt.slope(bt.b_hi))
        return other

    def step_costs(self, lam, slope_next=None):
        """Each step's least cost [kg] in each engine state at the price ``lam`` [kg/J], and the stored energy
        each choice uses [W]: ``(c_off[n, prev], x_off, c_on[n, on-state], x_on)``, the inputs of
        ``_ramp_states``. ``slope_next`` [-] replaces the least slope ``l'`` at which a running step's cooling
        load enters the next step's bus (default: ``self.slope_next``; 0 drops that load, a relaxation)."""
        dt, bt, n = self.dt, self.bt, len(self.base)
        caps = self.caps
        c_off, x_off = np.empty((n, 2)), np.empty((n, 2))       # what each choice costs and adds to the
        c_on, x_on = np.empty((n, len(caps))), np.empty((n, len(caps)))   # subgradient [W]
        if slope_next is None:
            slope_next = self.slope_next
        slope = slope_next if lam >= 0.0 else np.full(n, self.slope_max)
        c1s = lam * self.c1 * slope   # per W of P: the next step's cooling, its load part
        for prev in (0, 1):
            b0 = self.base + self.c0 * prev
            i = bt.internal(np.maximum(b0, bt.b_lo))
            c_off[:, prev] = np.where(b0 <= bt.b_hi, lam * i * dt, np.inf)
            x_off[:, prev] = i
            _, p_best, _ = _on_cost_steps(b0, lam, bt, self.xv, self.yv, c1s)
            # a convex cost: under a cap its least is at the cap or at the unconstrained least
            for col in ((0,) if prev == 0 else range(1, len(caps))):
                p = np.minimum(p_best, caps[col])
                b = b0 - p
                cost = np.interp(p, self.xv, self.yv) + c1s * p + lam * bt.internal(np.maximum(b, bt.b_lo))
                c_on[:, col] = np.where(b <= bt.b_hi * (1 + 1e-12), cost * dt, np.inf)
                x_on[:, col] = bt.internal(np.maximum(b, bt.b_lo)) + self.c1 * slope * p
        return c_off, x_off, c_on, x_on

    def compressor_term_J(self, lam):
        """The compressor's least stored energy [J] as the bound prices it (at the least slope of ``l``)."""
        return self.compressor_J * (self.compressor_slope if lam >= 0.0 else self.slope_max)

    def __call__(self, lam):
        """(L(lambda) [kg], its subgradient: stored energy the minimiser uses minus the run's [J])."""
        dt, n = self.dt, len(self.base)
        c_off, x_off, c_on, x_on = self.step_costs(lam)
        total, state = _ramp_states(c_off, c_on)
        k = np.arange(n)
        prev_on = np.concatenate([[0], state[:-1]]) > 0
        used = np.where(state == 0, x_off[k, prev_on.astype(int)], x_on[k, np.maximum(state - 1, 0)])
        comp = self.compressor_term_J(lam)
        return total + lam * (comp - self.target_J), float(np.sum(used) * dt) + comp - self.target_J


def _on_cost_steps(b0, lam, bt, xv, yv, c1s):
    """``_on_cost`` per step; steps with equal data are computed once."""
    uniq, inverse = np.unique(np.stack([b0, c1s]), axis=1, return_inverse=True)
    cost, p, i = _on_cost(uniq[0], lam, bt, xv, yv, uniq[1])
    inverse = inverse.ravel()
    return cost[inverse], p[inverse], i[inverse]


def lower_bound(vehicle, dem: BoundDemand) -> Bound:
    """Maximise ``L(lambda)`` (module docstring) for the trajectory ``dem`` (``bound_demand``)."""
    if not vehicle.battery.present:
        raise BoundError("input", f"vehicle {vehicle.name!r} has no battery")
    t0 = time.perf_counter()
    dual = _Dual(vehicle, dem)
    best = (-np.inf, 0.0, 0.0)
    lo, hi = 0.0, 1e-7          # [kg/J]: 0.36 kg per kWh, above any engine's fuel per stored kWh
    value, g = dual(lo)
    best = max(best, (value, lo, g))
    if g <= 0.0:                # the run's energy covers the whole demand: nothing to price
        hi = 0.0
    while hi > 0.0 and dual(hi)[1] > 0.0 and hi < 1e-4:
        hi *= 4.0
    for _ in range(BISECTIONS):
        mid = 0.5 * (lo + hi)
        value, g = dual(mid)
        best = max(best, (value, mid, g))
        if g > 0.0:
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-4 * hi:     # the price to 0.01 %: L is flat near its maximum
            break
    value, lam, g = best
    return Bound(lower_bound_kg=float(value), status="optimal", solve_s=time.perf_counter() - t0,
                 trajectory=dem.trajectory, soc_end=dem.soc_end, price_kg_per_kWh=lam * 3.6e6, gap_J=g)


def run_bound(result, *, until_s: float | None = None, soc_end: float | None = None,
              trajectory: str | None = None) -> Bound:
    """The bound of a run's own trajectory and end SOC (the run logged at every step; ``until_s``,
    ``soc_end``: ``ems.optimal.bound_demand.bound_demand``). A run that left aux unserved is refused: the
    bound covers the splits that serve them."""
    unserved_J = float(result.energy[E_AUX_UNSERVED])
    if unserved_J > 1.0:
        raise BoundError("input", f"the run left {unserved_J / 3.6e6:.3f} kWh of aux unserved: the bound of its "
                                  "trajectory covers the splits that serve the aux")
    return lower_bound(result.vehicle, bound_demand(result, until_s=until_s, soc_end=soc_end, trajectory=trajectory))


def reference_bound(result) -> Bound:
    """The bound of the optimisers' reference run (``ems.optimal.demand.reference_demand``) over the duty only,
    ending at the start SOC: what no split of the trajectory the NLP and the DP plan for can beat."""
    summ = result.summary()
    return run_bound(result, until_s=summ["duration_s"], soc_end=result.vehicle.battery.soc_initial,
                     trajectory=f"{summ['strategy']} on {result.duty.name} (reference, to the duty's end, at the "
                                "start SOC)")


def _vertices(fl):
    """The vertices of ``max_j (a_j + c_j P)`` on [0, P_max]: the pieces of the convex fuel estimate."""
    x = [0.0]
    order = np.argsort(fl.c)
    a, c = fl.a[order], fl.c[order]
    j = int(np.argmax(a + c * 0.0))
    while True:
        later = np.arange(len(c)) > j
        later &= c > c[j]
        if not np.any(later):
            break
        cross = (a[j] - a[later]) / (c[later] - c[j])
        k = np.flatnonzero(later)[int(np.argmin(cross))]
        xc = float(cross.min())
        if xc >= fl.p_max_W:
            break
        if xc > x[-1]:
            x.append(xc)
        j = k
    x.append(fl.p_max_W)
    xv = np.asarray(x)
    yv = np.max(fl.a[None, :] + fl.c[None, :] * xv[:, None], axis=1)
    return xv, yv
