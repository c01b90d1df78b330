"""Build the QVBS MDPs with Storm and write them as DRN files for ``bench_models.py`` (issue 11).

The Quantitative Verification Benchmark Set (https://qcomp.org, repository ``ahartmanns/qcomp``)
is not committed here.  Get it once, e.g.::

    git clone --depth 1 https://github.com/ahartmanns/qcomp ~/.cache/jostle-models/qvbs

then::

    python benchmarks/prep_models.py --qvbs ~/.cache/jostle-models/qvbs [--dir DIR] [--max-states N]

For every MDP instance of ``benchmarks/mdp/*/index.json`` whose Storm state count (as recorded in
the index) is at most ``--max-states`` (default 2e5), the JANI file is built with stormpy with the
benchmark's constants, and written to ``DIR/<model>.<params>.drn`` (default
``~/.cache/jostle-models``) with two additions:

* a state label ``goal``: the target set of one of the benchmark's own properties (the ``F``
  target of its first expected-reward property, else of its first unbounded reachability
  property), computed by Storm's model checker on the built model;
* exact doubles (``output_precision`` 17, so every probability round-trips);
* a state reward model ``unit`` (reward 1 in every state), so that ``R{"unit"}min/max=? [F "goal"]``
  is the expected number of steps, which is what jostle's analysis counts.

``DIR/manifest.json`` lists each instance: file, constants, sizes, the property the goal comes
from, and the build time.  stormpy is GPL: this script (like the benchmark) is never imported by
jostle.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

DEFAULT_DIR = Path("~/.cache/jostle-models").expanduser()

#: The model families of issue 11 (all QVBS MDPs that have instances under 2e5 states are tried
#: when ``--only`` is not given; these are the ones the issue names).
FAMILIES = ("consensus", "csma", "eajs", "firewire", "firewire_abst", "firewire_dl", "ij",
            "pacman", "philosophers-mdp", "pnueli-zuck", "rabin", "wlan", "wlan_dl", "zeroconf",
            "zeroconf_dl", "beb", "blocksworld", "boxworld", "cdrive", "echoring", "elevators",
            "exploding-blocksworld", "random-predicates", "rectangle-tireworld",
            "resource-gathering", "tireworld", "triangle-tireworld", "zenotravel")


def _fmt_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    return str(v)


def instances(qvbs: Path, *, max_states: int, only: set[str] | None) -> list[dict[str, Any]]:
    """The MDP instances of the benchmark set within the state limit, from the index files."""
    root = qvbs / "benchmarks" / "mdp" if (qvbs / "benchmarks").is_dir() else qvbs
    out: list[dict[str, Any]] = []
    for index in sorted(root.glob("*/index.json")):
        meta = json.loads(index.read_text())
        short = meta["short"]
        if only is not None and short not in only and index.parent.name not in only:
            continue
        props = meta.get("properties", [])
        for f in meta.get("files", []):
            fpv = "-".join(_fmt_value(p["value"]) for p in f.get("file-parameter-values", []))
            for opv in f.get("open-parameter-values", []):
                states = [s["number"] for s in opv.get("states", []) if "number" in s]
                if not states or states[0] > max_states:
                    continue
                vals = opv.get("values", [])
                consts = ",".join(f"{v['name']}={_fmt_value(v['value'])}" for v in vals)
                ov = "-".join(_fmt_value(v["value"]) for v in vals)
                tag = "-".join(x for x in (fpv, ov) if x)
                out.append({"name": f"{short}.{tag}" if tag else short, "family": short,
                            "file": str(index.parent / f["file"]), "constants": consts,
                            "qvbs_states": states[0], "properties": props})
    return out


def _target(prop: Any) -> Any | None:
    """The state formula phi of an unbounded ``P[F phi]`` / ``R[F phi]`` property, else None."""
    f = prop.get_raw_formula()
    if not hasattr(f, "subformula"):
        return None
    sub = f.subformula
    if type(sub).__name__ != "EventuallyFormula":
        return None
    return sub.subformula


def build_one(inst: dict[str, Any], out_dir: Path) -> dict[str, Any]:
    """Build one instance with stormpy and write its DRN file (goal label, unit rewards)."""
    import stormpy
    import stormpy.io
    from stormpy.developer import DirectEncodingExporterOptions, storage

    t0 = time.perf_counter()
    jm, props = stormpy.parse_jani_model(inst["file"])
    if inst["constants"]:
        jm, props = stormpy.instantiate_constants(jm, inst["constants"], props)
    kinds = {p["name"]: p.get("type", "") for p in inst["properties"]}
    order = sorted(range(len(props)), key=lambda i: (kinds.get(props[i].get_name(), "")
                                                      != "exp-reward", i))
    chosen = next((props[i] for i in order if _target(props[i]) is not None), None)
    if chosen is None:
        raise RuntimeError("no unbounded reachability property to take a goal from")
    model = stormpy.build_model(jm, [chosen])
    if not model.is_nondeterministic_model:
        raise RuntimeError(f"built a {model.model_type}, expected an MDP")
    goal = stormpy.model_checking(model, _target(chosen)).get_truth_values_vector()
    model.labeling.add_label("goal")
    model.labeling.set_states("goal", goal)
    rm = storage.SparseRewardModel(optional_state_reward_vector=[1.0] * model.nr_states)
    model.add_reward_model("unit", rm)
    build = time.perf_counter() - t0
    path = out_dir / f"{inst['name']}.drn"
    opts = DirectEncodingExporterOptions()
    opts.output_precision = 17  # round-trip doubles (Storm's default prints 10 digits)
    opts.allow_placeholders = False
    stormpy.io.export_to_drn(model, str(path), options=opts)
    return {"name": inst["name"], "family": inst["family"], "drn": str(path),
            "source": inst["file"], "constants": inst["constants"],
            "states": model.nr_states, "choices": model.nr_choices,
            "transitions": model.nr_transitions, "goal_states": goal.get_number_of_set_bits(),
            "goal_from": f"{chosen.get_name()}: {chosen.get_raw_formula()}",
            "build_seconds": round(build, 3)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--qvbs", type=Path, required=True,
                    help="a checkout of ahartmanns/qcomp (or its benchmarks/mdp folder)")
    ap.add_argument("--dir", type=Path, default=DEFAULT_DIR, help="output folder (default %(default)s)")
    ap.add_argument("--max-states", type=int, default=200_000)
    ap.add_argument("--only", default=None, help="comma-separated model families")
    args = ap.parse_args(argv)
    try:
        import stormpy  # noqa: F401
    except ImportError:
        print("prep_models.py needs stormpy (pip install stormpy; GPL, benchmarks only)",
              file=sys.stderr)
        return 1
    only = set(args.only.split(",")) if args.only else None
    args.dir.mkdir(parents=True, exist_ok=True)
    man_path = args.dir / "manifest.json"
    manifest = json.loads(man_path.read_text()) if man_path.exists() else {}
    for inst in instances(args.qvbs.expanduser(), max_states=args.max_states, only=only):
        try:
            entry = build_one(inst, args.dir)
        except Exception as e:  # a model Storm cannot build is reported, not fatal
            print(f"{inst['name']}: skipped ({type(e).__name__}: {e})", file=sys.stderr)
            continue
        manifest[entry["name"]] = entry
        man_path.write_text(json.dumps(manifest, indent=1, sort_keys=True) + "\n")
        print(f"{entry['name']}: {entry['states']} states, {entry['choices']} choices, "
              f"{entry['transitions']} transitions, goal from {entry['goal_from']} "
              f"({entry['build_seconds']} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
