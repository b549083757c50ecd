"""Case files: the declarative schema (``schema``), the component parameters (``params``), the loaders
of vehicle files (``vehicles``), of engine files and fuel maps (``engines``) and of duties and speed traces
(``duties``), shifts of repeated duties (``shift``) and duties as they really happen (``perturbations``).
Every error is a ``CaseError`` naming the file, the field and the value (``errors``).
"""
from sim.cases.duties import load_duty
from sim.cases.errors import CaseError
from sim.cases.vehicles import load_vehicle

__all__ = ["CaseError", "load_duty", "load_vehicle"]
