"""The ``ace-bt`` command line (SPEC "CLI").

What it is: argparse sub-commands ``run``, ``sweep``, ``report``, ``validate``, ``tree show``,
``plugins``, ``world generate|show`` and ``docs`` (the generated pages of docs/), and the one
place that turns failures into exit statuses: 0 success, 1 the mission failed, 2 bad input
(one line per error on stderr, never a traceback; ``ace-bt`` alone prints the help and exits
2, as argparse does for a missing argument). What it is not: any of the machinery it calls
(experiment, runner, sweep, tree, simulator).

``ACE_BT_DEBUG=1`` re-raises unexpected exceptions with their traceback (for developers).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path
from typing import Any

from ace_bt.errors import InputError, InputErrors

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


def _registry() -> Any:
    from ace_bt.plugins import Registry, make_plugin_manager

    pm = make_plugin_manager()
    return pm, Registry.collect(pm)


# ================================================================================ run ==


def _pick_experiment(args: argparse.Namespace, registry: Any) -> tuple[Any, str | None]:
    """The experiment a run uses, and a note to print about the choice.

    A bare ``ace-bt run`` drives experiments/baseline.yaml's course while the ACE mission
    (trees/ace_mission.yaml, which runs with ``--tree``) does not yet reach its goal on
    munich_mini: the README's first command must succeed on a fresh machine. It becomes the
    mission once the mission issue's bare-run figures are met (issue 15, item 6).
    """
    from ace_bt.experiment import default_experiment, load_experiment
    from ace_bt.paths import BASELINE_EXPERIMENT, DEFAULT_TREE, data_dir

    if args.experiment:
        return load_experiment(args.experiment), None
    if args.tree or args.course:
        return default_experiment(args.world), None
    baseline = data_dir("experiments") / BASELINE_EXPERIMENT
    mission = data_dir("trees") / DEFAULT_TREE
    note = (
        f"no experiment given: running {baseline.name} (the default world's course with the "
        f"baseline plugins); the ACE mission does not reach its goal yet, try it with "
        f"`ace-bt run --tree {mission}`"
    )
    return load_experiment(baseline), note


def _check_run_numbers(args: argparse.Namespace) -> None:
    """Bad numbers are bad input (exit 2), caught before anything loads."""
    from ace_bt.validation import SEED_RULE, is_seed

    if args.seed is not None and not is_seed(args.seed):
        raise InputError(f"--seed: {SEED_RULE}, got {args.seed}")
    limit = args.time_limit
    if limit is not None and not (math.isfinite(limit) and limit > 0):
        raise InputError(f"--time-limit: simulated seconds, a number > 0, got {limit:g}")


def _writable_dir(path: Path, flag: str, what: str = "this folder", shown: Any = None) -> Path:
    """Create ``path`` (a folder the command writes into) or say why it cannot be (exit 2)."""
    shown = path if shown is None else shown
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"{flag} {shown}: cannot create {what} ({exc.strerror or exc})") from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise InputError(f"{flag} {shown}: {what} is not writable")
    return path


def _writable_file(path: Path, flag: str) -> Path:
    """Make sure the folder of ``path`` (a file the command writes) exists and is writable."""
    if path.is_dir():
        raise InputError(f"{flag} {path}: is a folder, expected a file name")
    _writable_dir(path.parent, flag, f"its folder {path.parent}", shown=path)
    return path


def _stage_list(selections: dict[str, Any], skipped: dict[str, str]) -> str:
    """``slam=rbpf_grid, ..., exploration=frontiers (skipped: no behaviour reads ...)``."""
    return ", ".join(
        f"{s}={sel.plugin.name}" + (f" (skipped: {skipped[s]})" if s in skipped else "")
        for s, sel in selections.items()
    )


def cmd_run(args: argparse.Namespace) -> int:
    """``ace-bt run``: one episode."""
    from ace_bt.experiment import WorldSource, no_course
    from ace_bt.paths import DEFAULT_TREE, data_dir, folder_name
    from ace_bt.plugins import make_observer_manager
    from ace_bt.runner.episode import Episode, EpisodeConfig
    from ace_bt.tree import load_tree

    _check_run_numbers(args)
    _, registry = _registry()
    observers = make_observer_manager()  # the "ace_bt.observers" entry points, apart
    exp, note = _pick_experiment(args, registry)
    if note:
        print(f"ace-bt: {note}")
    source = WorldSource(path=Path(args.world)) if args.world else exp.worlds[0]
    if source.path is not None and not source.path.is_file():
        raise InputError("no such file", str(source.path))
    seed = args.seed if args.seed is not None else exp.seeds[0]
    course = bool(args.course or exp.course)
    selections = exp.selections(registry, args.variant)
    if args.gif:
        from ace_bt.runner.plots import GifFrames

        GifFrames()  # fails early with the install hint when pillow is missing
    tree_path = Path(args.tree) if args.tree else None
    if tree_path is None:
        tree_path = data_dir("trees") / "course.yaml" if course else exp.tree
    if tree_path is None:
        tree_path = data_dir("trees") / DEFAULT_TREE  # SPEC: the default mission tree
    if not tree_path.is_file():
        raise InputError("no such tree file (give --tree, or --course)", str(tree_path))
    tree = load_tree(tree_path, registry.behaviours)
    world = source.load()
    if course and not world.course:
        raise InputError(no_course(source.name))
    oracles = [s for s, sel in selections.items() if sel.plugin.name == "ground_truth"]
    if oracles:
        print(
            "ace-bt: using ground_truth (an oracle) for "
            + ", ".join(oracles)
            + "; summary.json lists it under 'oracles'"
        )
    limit = args.time_limit if args.time_limit is not None else exp.time_limit_s or 900.0
    out = (
        Path(args.out)
        if args.out
        else Path("runs") / folder_name(f"{exp.name}-{source.label}-s{seed}")
    )
    _writable_dir(out, "--out")
    record = _writable_file(Path(args.record), "--record") if args.record else None
    meta = {
        "experiment": exp.name,
        "variant": args.variant or "base",
        "world": world.name,
        "goal": world.goal_name,
        "tree": str(tree_path),
    }
    config = EpisodeConfig(
        world=world,
        selections=selections,
        tree=tree,
        seed=seed,
        course=course,
        time_limit_s=float(limit),
        out_dir=out,
        gif=args.gif,
        shaking=exp.shaking_for(args.variant),
        record=record,
        observers=observers,
        meta=meta,
    )
    episode = Episode(config)
    print(
        f"ace-bt: {'course' if course else tree.name} on {world.name}, seed {seed}, "
        f"stages {_stage_list(selections, episode.skip_reasons())}"
        + (", LMS400 shaking" if config.shaking else "")
    )
    result = episode.run()
    _print_summary(result.summary, out)
    for err in result.summary.get("plugin_errors", []):
        print(f"ace-bt: plugin error: {err['message']}", file=sys.stderr)
    return result.exit_code


def _print_summary(summary: dict[str, Any], out: Path) -> None:
    from ace_bt.runner.episode import SUMMARY_FIELDS

    verdict = "SUCCESS" if summary["success"] else "FAILED"
    print(f"{verdict}: {summary['reason']} after {summary['sim_time_s']:.1f} s simulated")
    for key in SUMMARY_FIELDS[2:]:
        value = summary.get(key)
        if isinstance(value, float):
            value = f"{value:.3f}"
        elif isinstance(value, dict):  # stage_ms, trav_accuracy: one line, key value pairs
            value = ", ".join(
                f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}" for k, v in value.items()
            )
        print(f"  {key:<22} {value}")
    print(f"  outputs in {out}/ (summary.json, events.jsonl, map.png)")


# ===================================================================== sweep / report ==


def cmd_sweep(args: argparse.Namespace) -> int:
    """``ace-bt sweep``: variants × seeds × worlds."""
    from ace_bt.sweep import run_sweep

    result = run_sweep(
        args.experiment,
        out=Path(args.out) if args.out else None,
        workers=args.workers,
        dask=args.dask,
        resume=args.resume,
        retry=[r for r in (args.retry or "").split(",") if r],
        time_limit_s=args.time_limit,
        episode_timeout_s=args.episode_timeout,
    )
    if result.report is not None:
        print(result.report.text)
        print()
    kept = f", {result.skipped} kept from before" if args.resume else ""
    print(f"ace-bt: ran {len(result.rows)} episodes{kept}; results in {result.csv_path}")
    if result.report is not None:
        print(f"ace-bt: wrote {result.report.markdown} and {result.report.plot}")
    return EXIT_OK


def cmd_report(args: argparse.Namespace) -> int:
    """``ace-bt report CSV [--against BASE_CSV]``: a table and plots, and the episodes paired
    with another sweep's."""
    from ace_bt.report import write_report

    report = write_report(args.csv)
    print(report.text)
    print(f"\nace-bt: wrote {report.markdown} and {report.plot}")
    if args.against:
        from ace_bt.paired import compare_files

        print(f"\nagainst {args.against}, episode by episode:")
        for comparison in compare_files(args.csv, args.against):
            print("\n".join(comparison.lines()))
    return EXIT_OK


# ========================================================================= validate ==


def validate_file(path: str, registry: Any) -> tuple[str | None, list[InputError]]:
    """(kind, errors) of one file; runs nothing."""
    from ace_bt.validation import FILE_KINDS, kind_of
    from ace_bt.yamlio import load_yaml

    try:
        doc = load_yaml(path)
    except InputError as exc:
        return None, [exc]
    kind = kind_of(doc)
    try:
        if kind == "tree":
            from ace_bt.tree import validate_tree_file

            return kind, validate_tree_file(path, registry.behaviours)
        if kind == "world":
            from ace_bt.sim import load_world

            load_world(path)
        elif kind == "dialogue":
            from ace_bt.sim import load_dialogue

            load_dialogue(path)
        elif kind == "experiment":
            from ace_bt.experiment import validate_experiment

            return kind, validate_experiment(path, registry)
        else:
            return None, [
                InputError(
                    "cannot tell what this file is: expected a top-level key "
                    + ", ".join(repr(key) for key, _ in FILE_KINDS[:-1])
                    + f" or {FILE_KINDS[-1][0]!r}",
                    path,
                    1,
                )
            ]
    except InputError as exc:
        return kind, [exc]
    except InputErrors as exc:
        return kind, exc.errors
    return kind, []


def cmd_validate(args: argparse.Namespace) -> int:
    """``ace-bt validate FILE...``: every error, file:line: path: message."""
    _, registry = _registry()
    bad = 0
    for path in args.files:
        kind, errors = validate_file(path, registry)
        if errors:
            bad += 1
            for err in errors:
                if err.file is None:
                    err.file = path
                print(str(err), file=sys.stderr)
        else:
            print(f"{path}: ok ({kind})")
    return EXIT_BAD_INPUT if bad else EXIT_OK


# ============================================================================ others ==


def cmd_tree_show(args: argparse.Namespace) -> int:
    """``ace-bt tree show T``."""
    from ace_bt import tree as tree_mod

    _, registry = _registry()
    spec = tree_mod.load_tree(args.tree, registry.behaviours)
    exporter = getattr(tree_mod, f"to_{args.format}", None)
    if exporter is None:
        from ace_bt.tree import export  # type: ignore[attr-defined]

        exporter = getattr(export, f"to_{args.format}")
    print(exporter(spec))
    return EXIT_OK


def cmd_plugins(args: argparse.Namespace) -> int:
    """``ace-bt plugins``: every stage, its plugins and their parameters."""
    from ace_bt.plugins import plugin_list
    from ace_bt.stages import DEFAULT_PLUGINS, STAGE_NAMES
    from ace_bt.validation import describe_params

    _, registry = _registry()
    listed = plugin_list(registry)
    for stage in STAGE_NAMES:
        print(f"{stage}:")
        plugins = [p for s, p in listed if s == stage]
        if DEFAULT_PLUGINS[stage] not in registry.stages[stage]:
            print(f"  ({DEFAULT_PLUGINS[stage]}: the default, not installed)")
        if not plugins:
            print("  (no plugin installed)")
        for plugin in plugins:
            mark = " (default)" if plugin.name == DEFAULT_PLUGINS[stage] else ""
            print(f"  {plugin.name}{mark}: {plugin.summary}")
            for name, tp, default in describe_params(plugin.params):
                print(f"      {name}: {tp} = {default!r}")
    _print_behaviours(registry)
    return EXIT_OK


def cmd_docs(args: argparse.Namespace) -> int:
    """``ace-bt docs``: regenerate docs/behaviours.md and docs/plugins.md (or --check them)."""
    from ace_bt import docgen

    return docgen.run(args)


def _print_behaviours(registry: Any) -> None:
    """Every behaviour and condition usable from tree YAML, with parameters and ports."""
    from ace_bt.validation import describe_params

    print("behaviours (tree YAML `type:`):")
    for name in sorted(registry.behaviours):
        cls = registry.behaviours[name]
        doc = (cls.__doc__ or "").strip().split("\n\n")[0].replace("\n", " ")
        kind = "condition" if getattr(cls, "IS_CONDITION", False) else "behaviour"
        print(f"  {name} ({kind}): {' '.join(doc.split())}")
        for pname, tp, default in describe_params(cls.Params):
            print(f"      param {pname}: {tp} = {default!r}")
        keys = getattr(cls, "DEFAULT_KEYS", {})
        for direction, table in (("in", cls.INPUT_PORTS), ("out", cls.OUTPUT_PORTS)):
            for port, info in table.items():
                tp = getattr(info.data_type, "__name__", str(info.data_type))
                key = keys.get(port, "(remap it)")
                print(f"      {direction:<3} {port}: {tp} = {key}")


def _blocks(text: str) -> tuple[int, int]:
    try:
        n, m = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected NxM (e.g. 3x3), got {text!r}") from None
    if n < 1 or m < 1:
        raise argparse.ArgumentTypeError("blocks must be at least 1x1")
    return n, m


def cmd_world_generate(args: argparse.Namespace) -> int:
    """``ace-bt world generate``."""
    import yaml

    from ace_bt.sim import generate_world, load_world
    from ace_bt.validation import SEED_RULE, is_seed

    if not is_seed(args.seed):
        raise InputError(f"--seed: {SEED_RULE}, got {args.seed}")
    out = _writable_file(Path(args.output), "--output")
    doc = generate_world(args.blocks, args.seed)
    load_world(doc, source="generated world")
    out.write_text(yaml.safe_dump(doc, sort_keys=False, default_flow_style=None))
    print(f"ace-bt: wrote {out}")
    return EXIT_OK


def cmd_world_show(args: argparse.Namespace) -> int:
    """``ace-bt world show``."""
    from ace_bt.sim import draw_world, load_world

    if not Path(args.file).is_file():
        raise InputError("no such file", args.file)
    world = load_world(args.file)
    draw_world(world, _writable_file(Path(args.output), "--output"))
    print(f"ace-bt: wrote {args.output}")
    return EXIT_OK


# ============================================================================ parser ==


def build_parser() -> argparse.ArgumentParser:
    """The argparse parser of every sub-command."""
    from ace_bt.sweep import DEFAULT_EPISODE_TIMEOUT_S

    p = argparse.ArgumentParser(
        prog="ace-bt",
        description="Behaviour-tree missions for the Autonomous City Explorer robot.",
        epilog="`ace-bt run` runs the default mission; `ace-bt COMMAND --help` shows a "
        "command's options. The user documentation is docs/README.md in the source checkout "
        "(file formats, node types, plugins, outputs).",
    )
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    run = sub.add_parser("run", help="run one episode (default: the default mission)")
    run.add_argument("--world", help="world YAML (default: the experiment's first world)")
    run.add_argument("--tree", help="tree YAML (default: the mission tree)")
    run.add_argument("--experiment", help="experiment YAML (stages, params, seeds)")
    run.add_argument("--variant", help="one of the experiment's variants")
    run.add_argument("--seed", type=int, help="episode seed (default: the first of the experiment)")
    run.add_argument("--course", action="store_true", help="drive the world's course")
    run.add_argument("--time-limit", type=float, help="simulated seconds (default 900)")
    run.add_argument("--out", help="output folder (default runs/<experiment>-<world>-s<seed>)")
    run.add_argument("--gif", action="store_true", help="also write episode.gif (pillow)")
    run.add_argument(
        "--record",
        help="record the sensor stream to this file (.pkl.gz); a recording is a pickle: "
        "replay only recordings you made or trust (loading one can run code)",
    )
    run.set_defaults(fn=cmd_run)

    sw = sub.add_parser("sweep", help="variants × seeds × worlds in parallel")
    sw.add_argument("experiment")
    sw.add_argument("--workers", type=int, default=None, help="processes (default: CPU count)")
    sw.add_argument("--dask", metavar="ADDRESS|local", help="run on a Dask cluster")
    sw.add_argument("--out", help="output folder (default sweeps/<experiment>)")
    sw.add_argument("--resume", action="store_true", help="skip episodes already in results.csv")
    sw.add_argument(
        "--retry",
        metavar="errors,timeout",
        help="with --resume: run again the rows whose reason is an error or a timeout",
    )
    sw.add_argument("--time-limit", type=float, help="simulated seconds per episode")
    sw.add_argument(
        "--episode-timeout",
        type=float,
        default=DEFAULT_EPISODE_TIMEOUT_S,
        metavar="S",
        help="wall-clock seconds per episode before it is a 'timeout' row "
        f"(default {DEFAULT_EPISODE_TIMEOUT_S:.0f})",
    )
    sw.set_defaults(fn=cmd_sweep)

    rep = sub.add_parser("report", help="table and plots of a sweep's results.csv")
    rep.add_argument("csv")
    rep.add_argument(
        "--against",
        metavar="BASE_CSV",
        help="also pair each episode with the same (variant, world, seed) of another sweep: "
        "which ones flipped, exact McNemar test, contacts, paired differences",
    )
    rep.set_defaults(fn=cmd_report)

    val = sub.add_parser("validate", help="check trees, worlds, dialogues, experiments")
    val.add_argument("files", nargs="+", metavar="FILE")
    val.set_defaults(fn=cmd_validate)

    tree = sub.add_parser("tree", help="tree tools")
    tsub = tree.add_subparsers(dest="tree_command", metavar="show", required=True)
    show = tsub.add_parser("show", help="print a tree")
    show.add_argument("tree")
    show.add_argument("--format", choices=("unicode", "dot", "xml"), default="unicode")
    show.set_defaults(fn=cmd_tree_show)

    plugins = sub.add_parser("plugins", help="every stage, its plugins and parameters")
    plugins.set_defaults(fn=cmd_plugins)

    docs = sub.add_parser(
        "docs",
        help="regenerate docs/behaviours.md and docs/plugins.md from the registry",
        description="Render the generated reference pages (node types, stage plugins) from "
        "the plugin registry of the ace-bt distribution.",
    )
    from ace_bt.docgen import add_arguments

    add_arguments(docs)
    docs.set_defaults(fn=cmd_docs)

    world = sub.add_parser("world", help="world tools")
    wsub = world.add_subparsers(dest="world_command", metavar="generate|show", required=True)
    gen = wsub.add_parser("generate", help="generate a city (varied, checked reachable)")
    gen.add_argument(
        "--blocks", type=_blocks, default=None, metavar="NxM", help="blocks (default 3x3)"
    )
    gen.add_argument("--seed", type=int, default=0)
    gen.add_argument("-o", "--output", required=True, metavar="FILE")
    gen.set_defaults(fn=cmd_world_generate)
    wshow = wsub.add_parser("show", help="draw a world to PNG")
    wshow.add_argument("file")
    wshow.add_argument("-o", "--output", required=True, metavar="PNG")
    wshow.set_defaults(fn=cmd_world_show)
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``ace-bt`` console script; returns the exit status."""
    from ace_bt.plugins import PluginFailure

    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:  # like a missing required argument: usage on stderr, exit 2
        parser.print_help(sys.stderr)
        return EXIT_BAD_INPUT
    try:
        return int(args.fn(args))
    except InputErrors as exc:
        for err in exc.errors:
            print(f"ace-bt: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except InputError as exc:
        print(f"ace-bt: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except PluginFailure as exc:
        print(f"ace-bt: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("ace-bt: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader went away (`ace-bt plugins | head`): not an error of ours. Point stdout
        # at devnull so the interpreter's final flush does not raise again.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except Exception as exc:
        if os.environ.get("ACE_BT_DEBUG"):
            raise
        print(
            f"ace-bt: internal error: {type(exc).__name__}: {exc} "
            "(set ACE_BT_DEBUG=1 for a traceback)",
            file=sys.stderr,
        )
        return 3


if __name__ == "__main__":
    sys.exit(main())
