"""What the viscometer commands print and write besides the numbers: the ``--export`` step, the tail of a summary."""

from __future__ import annotations

import math

__all__ = ["export_budget", "export_deck", "print_notes_and_outputs", "EXPORT_ONLY_BUDGET"]


#: the wall-time budget (s) of a plan whose deck is only written here: none (a Spec with infinite=True takes it)
EXPORT_ONLY_BUDGET = math.inf


def export_budget(args) -> float | None:
    """The wall-time budget of the plan: an export that runs nothing here (``--export`` without ``--out``) is not
    refused for the time its deck would take (the plan it prints still predicts it); ``--max-wall-time`` holds."""
    if args.max_wall_time is None and getattr(args, "export", None) and not getattr(args, "out", None):
        return EXPORT_ONLY_BUDGET
    return args.max_wall_time


def export_deck(visc, args) -> bool:
    """``--export DIR``: write the deck and say so; True when nothing else is to run (no ``--out``)."""
    from multiscale.jsonio import print_json

    if not args.export:
        return False
    deck = visc.export(args.export, force=getattr(args, "force", False))
    seeds = list(visc.setup.seeds)
    # the deck is one replica's; the plan counts all of them
    rest = ", ".join(map(str, seeds[1:])) if len(seeds) <= 4 else f"{seeds[1]}..{seeds[-1]}"
    many = (f"; the deck is replica 1 of {len(seeds)} (seed {seeds[0]}; the steps above count all {len(seeds)}): the "
            f"others differ only in their seed (--seed {rest}) and the viscometer averages them") if len(seeds) > 1 else ""
    if args.json:
        print_json({"exported": str(deck), "plan": visc.setup.plan.as_dict(), "replica_seeds": seeds})
    else:
        print(f"wrote {deck} ({visc.setup.plan.summary()}); run it with: lmp -in in.lammps{many}")
    return not args.out


def print_notes_and_outputs(res) -> None:
    """The last lines of every viscometer summary: its notes, then the files written."""
    for n in res.notes:
        print(f"  note: {n}")
    if res.output:
        print(f"  wrote {res.output}" + (f" and {res.plot_path}" if res.plot_path else ""))
