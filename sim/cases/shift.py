"""A shunting shift: one duty done several times in a row (``sim.cases.duties.load_duty(path, repeat=N)``).

Between two rounds the locomotive returns to where the duty starts, with the train it starts with (the
wagons of the last move are left where that move put them), at the track's speed limits, and waits there
the duty's start dwell (the next shunting order) before the next round's first move. A duty that already
ends where it starts needs no return move: the start dwell is added to its last dwell. The result is an
ordinary duty, so that every strategy, the optimisers and the figures work on it unchanged; its name is
``<name>x<N>``.
"""
from __future__ import annotations

import copy


def repeated(duty: dict, rounds: int) -> dict:
    """The validated duty table ``duty`` (``sim.cases.duties.DUTY``) done ``rounds`` times in a row."""
    if rounds < 1 or int(rounds) != rounds:
        raise ValueError(f"a duty is repeated a whole number of times >= 1, got {rounds!r}")
    if rounds == 1:
        return duty
    start = duty["start"]
    moves = duty["move"]
    back = {**moves[0], "to_m": start["position_m"], "max_speed_kmh": None, "dwell_s": start["dwell_s"],
            "hauled_t": start["hauled_t"], "wagons": start["wagons"],
            "wagon_type": start["wagon_type"] or moves[0]["wagon_type"], "note": "back to the start"}
    closes = moves[-1]["to_m"] == start["position_m"]
    out = copy.copy(duty)
    out["move"] = []
    for r in range(rounds):
        one = [dict(m) for m in moves]
        if r < rounds - 1:
            if closes:
                one[-1]["dwell_s"] += start["dwell_s"]
            else:
                one.append(dict(back))
        out["move"] += one
    out["name"] = f"{duty['name']}x{rounds}"
    if duty.get("title") is not None:
        out["title"] = f"{duty['title']}, {rounds} times"
    return out
