"""The modelling choices behind ``ems reproduce``'s figures, each with what it is replaced by in its
sensitivity row (``ems.studies.reproduce``).

A choice is one reading of the paper or one physical model, sourced where it is defined (the rule
modules, the component modules, the case files). Its row runs the whole study again with that choice
alone replaced (by the paper's literal wording where the paper allows two readings, or by the model used
before), and reports how both mean savings move: the residual between our savings and the paper's is
explained by computed rows, not by sentences.

A choice changes the strategies' options (``options``: per variant, the options to use instead) or the
cases (``cases``: the name of a function in ``CASE_EDITS`` that the worker applies to the loaded vehicle and
duty before the run, since the jobs name case files; none so far).
"""
from __future__ import annotations

from dataclasses import dataclass, field

from ems.rules.cooldown import COOLDOWN_S, COOLDOWN_SOURCED_S

HYBRIDS = ("diesel-preferred", "battery-preferred")
ALL = ("conventional",) + HYBRIDS


@dataclass(frozen=True)
class Choice:
    name: str
    study: str              # what the main study does
    instead: str            # what the row does
    options: dict = field(default_factory=dict)   # variant -> options replacing the study's for that variant
    cases: str = ""         # a CASE_EDITS name, applied to vehicle and duty in the worker
    variants: tuple = ALL   # the variants the row must run again (the others keep the study's runs)


def study_options(p_max_W: float) -> dict:
    """The study's options per variant (the paper's readings): every engine cools down the paper's 15 minutes
    after its last load (``ems.rules.cooldown``); the hybrids charge "with maximum power" (section V.D, of
    both hybrid variants' final charge), i.e. at the generator set's largest DC power ``p_max_W``."""
    return {"conventional": {"cooldown_s": COOLDOWN_S},
            "diesel-preferred": {"cooldown_s": COOLDOWN_S, "p_charge_W": p_max_W},
            "battery-preferred": {"cooldown_s": COOLDOWN_S, "p_charge_W": p_max_W}}


def choices(p_max_W: float) -> list[Choice]:
    """Every choice with its row (``p_max_W``: the hybrid's largest DC power, for the charging options)."""
    base = study_options(p_max_W)

    def hybrids(**kw):
        return {v: {**base[v], **kw} for v in HYBRIDS}

    return [
        Choice("cooldown_alike",
               "every engine idles 15 min after its last load (the paper's reason, engine protection, for all)",
               "the paper's literal ending: only the diesel 744 idles 15 min; the hybrids stop once charged",
               hybrids(cooldown_s=0.0), variants=HYBRIDS),
        Choice("cooldown_sourced",
               "15 min cool-down for every engine (the paper's)",
               f"{COOLDOWN_SOURCED_S / 60:.0f} min for every engine, the 744 included (Caterpillar, Detroit Diesel "
               "manuals: 3-5 min after load)",
               {v: {**base[v], "cooldown_s": COOLDOWN_SOURCED_S} for v in ALL}),
        Choice("charge_max_power",
               "the hybrids charge at the generator set's largest power (the paper's 'maximum power')",
               "charging at the best point (least fuel per DC kWh, the tool's default)",
               {v: {k: x for k, x in base[v].items() if k != "p_charge_W"} for v in HYBRIDS}, variants=HYBRIDS),
    ]


CASE_EDITS: dict = {}   # name -> fn(vehicle, duty) -> (vehicle, duty): a physics choice replaced in a row


def edit_cases(name: str, vehicle, duty):
    """The vehicle and duty with the case edit ``name`` applied ('' leaves them)."""
    return (vehicle, duty) if not name else CASE_EDITS[name](vehicle, duty)
