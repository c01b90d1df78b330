"""``jostle learn``: a task with confidence sets from a log of robot steps (issue 17)."""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any

from jostle.commands._common import OK, emit_json, format_table

__all__ = ["register"]


def register(sub: Any) -> None:
    """Add the ``learn`` command to the CLI's subparsers."""
    p = sub.add_parser("learn", help="learn a task with confidence sets from a log of steps",
                       description="Count (state, action, next state) in a CSV or JSON Lines log "
                       "(columns episode, step, state, action, next_state), build the empirical "
                       "task and confidence sets at the given level, and bound the expected steps "
                       "of the uniform random strategy from the episodes' first states.")
    p.add_argument("log", type=Path, help="CSV (with header) or .jsonl log, one row per step")
    p.add_argument("--goal", action="append", required=True, metavar="LABEL",
                   help="goal state label (repeat for several)")
    p.add_argument("--confidence", type=float, default=0.95, help="1 - delta (default 0.95)")
    p.add_argument("--bound", choices=("weissman", "clopper-pearson"), default="weissman")
    p.add_argument("--support", choices=("states", "observed"), default="states",
                   help="outcomes of each confidence set: every state of the log (no assumption) or "
                   "only the observed successors (assumes unseen ones have probability 0)")
    p.add_argument("--discretise", action="append", default=None, metavar="FEATURE=E1,E2,...",
                   help="bin a continuous feature (columns FEATURE and next_FEATURE) by these edges")
    p.add_argument("-o", "--output", type=Path, default=None,
                   help="write the learned task file (TOML or JSON): the empirical distributions "
                   "with the confidence sets inline (intervals, or radius.ACTION.STATE for L1 "
                   "balls); jostle analyze OUTPUT analyses both")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=_learn)


def _fin(x: float) -> Any:
    return x if math.isfinite(x) else "inf"


def _remove_stale_sidecar(task_file: Path) -> None:
    """Delete ``TASK.sets.json`` when it is a confidence-set sidecar (older ``jostle learn -o``)."""
    from jostle.io.files import SIDECAR_FORMAT, sidecar_path

    side = sidecar_path(task_file)
    try:
        with side.open("rb") as f:
            head = f.read(4096)
    except OSError:
        return
    if SIDECAR_FORMAT.encode() in head:
        side.unlink(missing_ok=True)


def _learn(args: Any) -> int:
    from jostle.io import save_task
    from jostle.learn import Discretiser, count_transitions, learn_task

    disc = Discretiser.parse(args.discretise) if args.discretise else None
    counts = count_transitions(args.log, discretiser=disc)
    lt = learn_task(counts, args.goal, confidence=args.confidence, bound=args.bound,
                    support=args.support, name=args.log.stem)
    band = lt.expected_steps()
    m = lt.task.model
    out: dict[str, Any] = {"states": lt.task.n_states, "pairs": int((m.pair_action >= 0).sum()),
           "unvisited": [f"{s}/{a}" for s, a in lt.unvisited],
           "dead_ends": list(lt.dead_ends), "confidence": lt.confidence, "bound": lt.bound,
           "support": lt.support, "steps_logged": counts.n_steps, "episodes": counts.n_episodes,
           "expected_steps": band.to_dict(), "statement": lt.statement}
    if args.output is not None:
        # the confidence sets go inline (intervals or radius.ACTION.STATE); a sidecar left by an
        # older jostle learn -o at the same path would otherwise be read as stale sets
        desc = (f"learned by jostle learn from {args.log.name}: {counts.n_steps} steps, "
                f"{counts.n_episodes} episodes; confidence sets: {lt.bound} bound, "
                f"support {lt.support}, delta per state-action {lt.delta_pair:.6g}; {lt.statement}")
        save_task(lt.task, args.output, ambiguity=lt.ambiguity, description=desc)
        _remove_stale_sidecar(args.output)
        out["task_file"] = str(args.output)
    if args.json:
        emit_json(out)
        return OK
    e = band
    w = sys.stdout.write
    w(f"log: {counts.n_steps} steps, {counts.n_episodes} episodes; {out['states']} states, "
      f"{out['pairs']} visited state-actions\n")
    w(format_table([["point", _fin(e.point)], ["lower (best case)", _fin(e.lower)],
                    ["upper (worst case)", _fin(e.upper)]],
                   header=["expected steps from the start", "value"]) + "\n")
    w(lt.statement + "\n")
    if lt.unvisited:
        shown = ", ".join(out["unvisited"][:10]) + (" ..." if len(lt.unvisited) > 10 else "")
        w(f"unvisited state-actions ({len(lt.unvisited)}; not actions of the learned task): {shown}\n")
    if lt.dead_ends:
        w(f"states with no visited action (dead ends, infinite time): {', '.join(lt.dead_ends)}\n")
    return OK
