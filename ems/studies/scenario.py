"""Scenarios of a sizing study (``ems sweep``): a vehicle case with some fields changed, written as a case file.

A scenario is the base vehicle file with assignments ``path = value`` applied; it is written as a TOML
case file (``write_toml``) into the sweep's folder, so that every worker (a local process or a Dask
worker) loads it with the one loader, ``sim.cases.vehicles.load_vehicle``, and every check of that loader
applies to it. The engine file is named by its absolute path in the written file.

What may be swept (``parse_set``):

* any numeric field of the vehicle file, by its dotted path (``battery.cell_resistance_mohm``,
  ``engine.ramp_up_kW_per_s``, ``locomotive.max_speed_kmh``, ...); values ``start:stop:step`` (stop
  included when the steps reach it) or a comma list; a count (``traction_motor.count``) takes whole
  numbers only;
* ``battery.capacity_kWh``, the installed energy, which the file does not hold: it is met by the number of
  parallel strings, ``strings_in_parallel = round(capacity / (cells_in_series x cell_capacity_Ah x
  cell_nominal_V))`` (at least 1), the string voltage, the cell and so the C-rates staying as they are.
  The energy actually installed (``installed_kWh``: 100 kWh asked is 6 strings, 103.5 kWh with the
  hybrid 744's strings) is what the results report and the figures plot;
* any numeric field of the engine file, as ``engine_file.<field>`` (``engine_file.idle_fuel_lph``,
  ``engine_file.friction.fmep_const_bar``, ...): the scenario's engine file is the vehicle's (or the swapped
  one) with that field changed, written beside the scenario's vehicle file (``make_scenario`` returns it);
* ``engine``: engine case files (a comma list; a glob such as ``cases/engines/*.toml`` is expanded here,
  in sorted order), each replacing the vehicle's ``[engine] file``; the vehicle's ramps stay, and the
  generator is matched to the engine (an estimate): ``generator.rated_current_A`` in proportion to the
  engine's rated power (same voltage, speed, power factor, efficiency, so its nominal losses scale with
  the power), unless ``--set`` gives it. The generator's mass and inertia stay as they are.

The grid, the product of the axes, has at most ``MAX_SCENARIOS`` scenarios (``check_grid_size``: checked
before any file is written). Engine files (``--set engine=``) are read and checked by the engine schema
(``read_engine_case``): a vehicle file given there is one line naming it. ``vehicle_files`` and
``contents_hash`` give what a sweep's resume key holds of the files a scenario reads.

Derived changes (``make_scenario``): the locomotive's mass follows its components. The battery weighs
``cells x cell_mass_kg x pack_mass_factor`` (fields of the vehicle's ``[battery]``) and the engine its
``mass_kg`` (engine file, paper Table I: dry + fill); the scenario's ``locomotive.mass_t`` is the base
file's plus the changes of both, and so is ``adhesion_mass_t`` (equal to the mass when it was so in the
base file: all axles powered). When a mass is not given in the files, the mass is left as it is and
``mass_derived`` is false. A ``locomotive.mass_t`` (or ``adhesion_mass_t``) set by ``--set`` is taken as
given. A mass above ``MASS_LIMIT_T`` is run and reported (``over_mass_limit``), not refused.
"""
from __future__ import annotations

import copy
import difflib
import glob
import hashlib
import math
from pathlib import Path

import tomli_w

from sim.cases.engines import ENGINE as ENGINE_SCHEMA
from sim.cases.errors import CaseError
from sim.cases.schema import Int, Num, Table
from sim.cases.vehicles import VEHICLE, three_phase_power_W

MAX_SCENARIOS = 10000        # a grid's product of axes (scenario files written, tasks run): checked first
MASS_LIMIT_T = 74.0          # paper: the 744's nominal weight, 74 t (four axles: 18.5 t axle load)
CAPACITY = "battery.capacity_kWh"
ENGINE = "engine"
ENGINE_FILE = "engine_file."   # prefix of a field of the engine file


class SweepError(ValueError):
    """A wrong ``--set`` (path or values): one line."""


# ---- the paths that may be swept --------------------------------------------------------------------

def numeric_fields(table: Table = VEHICLE, where="") -> dict:
    """Every numeric field of the vehicle schema: dotted path -> field."""
    out = {}
    for f in table.fields:
        dotted = f"{where}.{f.key}" if where else f.key
        if isinstance(f, Table):
            out.update(numeric_fields(f, dotted))
        elif isinstance(f, (Num, Int)):
            out[dotted] = f
    return out


FIELDS = numeric_fields()
ENGINE_FIELDS = {ENGINE_FILE + k: f for k, f in numeric_fields(ENGINE_SCHEMA).items()}


def _values(path, spec, integer):
    spec = spec.strip()
    try:
        if ":" in spec:
            parts = spec.split(":")
            if len(parts) != 3:
                raise ValueError
            start, stop, step = (float(p) for p in parts)
            if not all(math.isfinite(x) for x in (start, stop, step)):
                raise ValueError
            if step <= 0 or stop < start:
                raise SweepError(f"--set {path}={spec}: start:stop:step needs step > 0 and stop >= start")
            n = int(math.floor((stop - start) / step + 1e-9)) + 1
            if n > 100000:
                raise SweepError(f"--set {path}={spec}: {n} values; at most 100000")
            values = [float(f"{start + k * step:.12g}") for k in range(n)]
        else:
            values = [float(v) for v in spec.split(",") if v.strip()]
            if not values or not all(math.isfinite(v) for v in values):
                raise ValueError
    except ValueError as exc:
        if isinstance(exc, SweepError):
            raise
        raise SweepError(f"--set {path}={spec}: values must be start:stop:step or a comma list of numbers") from None
    if integer:
        if any(v != int(v) for v in values):
            raise SweepError(f"--set {path}={spec}: {path} counts something and takes whole numbers only")
        values = [int(v) for v in values]
    return list(dict.fromkeys(values))


def read_engine_case(path) -> dict:
    """An engine case file read and checked by the project's schema (``sim.cases.engines.ENGINE``): a file
    that is not one (a vehicle file given to ``--set engine=``, not TOML, not UTF-8) is a SweepError naming
    the file and the field."""
    from sim.cases.schema import read_toml
    try:
        return ENGINE_SCHEMA.read(Path(path), "", read_toml(path))
    except CaseError as exc:
        raise SweepError(f"--set engine: {exc.path} is not an engine case file ({exc.field}: {exc.message})") from None


def _engine_files(spec):
    files = []
    for item in (s.strip() for s in spec.split(",")):
        if not item:
            continue
        if any(c in item for c in "*?["):
            found = sorted(glob.glob(item))
            if not found:
                raise SweepError(f"--set engine={spec}: no file matches {item!r}")
            files += found
        else:
            if not Path(item).is_file():
                raise SweepError(f"--set engine={spec}: no engine file {item!r}")
            files.append(item)
    if not files:
        raise SweepError(f"--set engine={spec}: give engine case files (a comma list or a glob)")
    files = list(dict.fromkeys(str(Path(f).resolve()) for f in files))
    for f in files:
        read_engine_case(f)
    return files


def parse_set(text: str) -> tuple[str, list]:
    """``"battery.capacity_kWh=100:400:50"`` -> (path, values); a wrong path or value is a SweepError."""
    if "=" not in text:
        raise SweepError(f"--set {text!r}: expected PATH=VALUES, e.g. battery.capacity_kWh=100:400:50")
    path, spec = (s.strip() for s in text.split("=", 1))
    if path == ENGINE:
        return path, _engine_files(spec)
    if path == CAPACITY:
        return path, _values(path, spec, integer=False)
    if path in FIELDS or path in ENGINE_FIELDS:
        field = FIELDS.get(path) or ENGINE_FIELDS[path]
        return path, _values(path, spec, integer=isinstance(field, Int))
    known = [CAPACITY, ENGINE] + list(FIELDS) + list(ENGINE_FIELDS)
    near = difflib.get_close_matches(path, known, n=1)
    hint = (f"; did you mean {near[0]!r}?" if near else
            " (a numeric field of the vehicle file, engine_file.<a field of the engine file>, battery.capacity_kWh "
            "or engine)")
    raise SweepError(f"--set {path!r}: not a field that can be swept{hint}")


def parse_sets(texts) -> list[tuple[str, list]]:
    axes = [parse_set(t) for t in texts]
    paths = [p for p, _ in axes]
    dup = sorted({p for p in paths if paths.count(p) > 1})
    if dup:
        raise SweepError(f"--set {dup[0]!r} given twice")
    if CAPACITY in paths and "battery.strings_in_parallel" in paths:
        raise SweepError("--set: battery.capacity_kWh and battery.strings_in_parallel both set the strings; give one")
    check_grid_size(axes)
    return axes


def check_grid_size(axes, limit: int = MAX_SCENARIOS):
    """The grid's size (the product of the axes' lengths) against ``limit``, before any scenario file is
    written; a SweepError with the axes' sizes and the limit."""
    n = math.prod(len(v) for _, v in axes)
    if n > limit:
        sizes = " x ".join(f"{len(v)} ({p})" for p, v in axes)
        raise SweepError(f"--set: the grid has {n} scenarios ({sizes}); at most {limit}: "
                         f"split the sweep or use coarser steps")
    return n


# ---- one scenario -----------------------------------------------------------------------------------

def _battery_mass_kg(b):
    if b is None:
        return 0.0
    if "cell_mass_kg" not in b or "pack_mass_factor" not in b:
        return None
    return b["cells_in_series"] * b["strings_in_parallel"] * b["cell_mass_kg"] * b["pack_mass_factor"]


def _engine_info(path):
    data = read_engine_case(path)
    return data["name"], data["rated_power_kW"], data["mass_kg"]


def _set(data, path, value):
    *tables, key = path.split(".")
    t = data
    for name in tables:
        t = t.setdefault(name, {})
    t[key] = value


def _get(data, path):
    t = data
    for name in path.split("."):
        t = t[name]
    return t


def engine_scenario(engine_file, assignments: dict) -> dict | None:
    """The engine file's data with the ``engine_file.*`` assignments applied and its map named by absolute
    path (to be written elsewhere), or None without such assignments."""
    changes = {p[len(ENGINE_FILE):]: v for p, v in assignments.items() if p.startswith(ENGINE_FILE)}
    if not changes:
        return None
    from sim.cases.schema import read_toml
    engine_file = Path(engine_file)
    read_engine_case(engine_file)
    data = read_toml(engine_file)                 # as written (the checked table has every default filled in)
    data["fuel_map"]["file"] = str((engine_file.parent / data["fuel_map"]["file"]).resolve())
    for path, value in changes.items():
        _set(data, path, value)
    return data


def make_scenario(base_file, base: dict, assignments: dict) -> tuple[dict, dict]:
    """The scenario's vehicle data (to write) and what the results report of it (installed energy,
    engine, masses). ``base``: the base vehicle file as parsed TOML; ``assignments``: path -> value. With
    ``engine_file.*`` assignments the vehicle's ``engine.file`` is left for the caller to point at the
    file of ``engine_scenario``."""
    base_file = Path(base_file)
    data = copy.deepcopy(base)
    base_engine = str((base_file.parent / base["engine"]["file"]).resolve())
    engine = assignments.get(ENGINE, base_engine)
    data["engine"]["file"] = engine
    b = data.get("battery")
    for path, value in assignments.items():
        if path == ENGINE or path.startswith(ENGINE_FILE):
            continue
        if path == CAPACITY:
            if b is None:
                raise SweepError(f"--set {CAPACITY}: the vehicle {base_file} has no battery")
            string_kWh = b["cells_in_series"] * b["cell_capacity_Ah"] * b["cell_nominal_V"] / 1e3
            b["strings_in_parallel"] = max(1, int(math.floor(value / string_kWh + 0.5)))
            continue
        try:
            _get(data, path)
        except (KeyError, TypeError):
            raise SweepError(f"--set {path}: the vehicle {base_file} has no such field (an optional table?)") from None
        _set(data, path, value)

    eng_name, eng_kW, eng_mass = _engine_info(engine)
    _, base_kW, base_eng_mass = _engine_info(base_engine)
    g = data["generator"]
    if engine != base_engine and "generator.rated_current_A" not in assignments:
        # estimate: a generator matched to the engine (same voltage, speed, efficiency): current in proportion
        # to the engine's rated power; the 400 kW GSV 280 would otherwise pass a 970 kW engine's power
        g["rated_current_A"] = round(g["rated_current_A"] * eng_kW / base_kW, 6)
    m_bat, m_bat0 = _battery_mass_kg(b), _battery_mass_kg(base.get("battery"))
    lo, lo0 = data["locomotive"], base["locomotive"]
    derived = None not in (m_bat, m_bat0) and (engine == base_engine or None not in (eng_mass, base_eng_mass))
    if derived:
        delta_t = ((m_bat - m_bat0) + ((eng_mass - base_eng_mass) if engine != base_engine else 0.0)) / 1e3
        if "locomotive.mass_t" not in assignments:
            lo["mass_t"] = round(lo0["mass_t"] + delta_t, 6)
        if "locomotive.adhesion_mass_t" not in assignments:
            if lo0["adhesion_mass_t"] == lo0["mass_t"]:
                lo["adhesion_mass_t"] = lo["mass_t"]
            else:
                lo["adhesion_mass_t"] = round(min(lo0["adhesion_mass_t"] + delta_t, lo["mass_t"]), 6)
    installed = (b["cells_in_series"] * b["strings_in_parallel"] * b["cell_capacity_Ah"] * b["cell_nominal_V"] / 1e3
                 if b is not None else 0.0)
    gen_kW = three_phase_power_W(g["rated_voltage_V"], g["rated_current_A"], g["power_factor"]) / 1e3  # eq. 28
    info = {"engine_model": eng_name, "engine_kW": eng_kW, "generator_kW": round(gen_kW, 3),
            "installed_kWh": round(installed, 6), "strings_in_parallel": b["strings_in_parallel"] if b is not None else 0,
            "battery_mass_t": None if m_bat is None else round(m_bat / 1e3, 6),
            "mass_t": float(lo["mass_t"]), "adhesion_mass_t": float(lo["adhesion_mass_t"]),
            "mass_derived": bool(derived), "over_mass_limit": bool(lo["mass_t"] > MASS_LIMIT_T + 1e-9)}
    return data, info


def label(assignments: dict) -> str:
    """``battery.capacity_kWh=100 engine=cat_c15``; ``base`` without assignments."""
    return " ".join(f"{p}={Path(v).stem if p == ENGINE else f'{v:g}'}" for p, v in assignments.items()) or "base"


def scenario_id(text: str) -> str:
    return hashlib.sha1(text.encode()).hexdigest()[:12]


def vehicle_files(vehicle_file) -> list[Path]:
    """Every file a run of the vehicle case reads: the vehicle file, its engine file and the engine's fuel
    map (resolved as the loaders resolve them, ``sim.cases.schema.referenced_file``)."""
    from sim.cases.schema import read_toml, referenced_file
    vehicle_file = Path(vehicle_file).resolve()
    engine = referenced_file(vehicle_file, "engine.file", read_toml(vehicle_file)["engine"]["file"])
    fuel_map = referenced_file(engine, "fuel_map.file", read_toml(engine)["fuel_map"]["file"])
    return [vehicle_file, engine, fuel_map]


def contents_hash(files) -> str:
    """SHA-256 (16 hex digits) of the files' contents in order, each length-prefixed (so no two lists of
    contents give the same stream): what a resumed task's inputs are known by."""
    h = hashlib.sha256()
    for f in files:
        data = Path(f).read_bytes()
        h.update(len(data).to_bytes(8, "little"))
        h.update(data)
    return h.hexdigest()[:16]


def write_toml(data: dict) -> str:
    """TOML text of a case table (``tomli_w``, the writer that matches ``tomllib``)."""
    return tomli_w.dumps(data)
