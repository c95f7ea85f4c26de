"""The ``d2cbrl`` command.

``d2cbrl train``   one training run (flags for every field of :class:`~d2cbrl.config.TrainConfig`)
``d2cbrl render``  a GIF of an episode: a random policy, or the final policy of a trained run
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, get_args, get_origin, get_type_hints

from d2cbrl import kernels
from d2cbrl.config import TrainConfig, leaf_fields, section_type


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


def _episode_list(text: str) -> tuple[int, ...]:
    try:
        values = tuple(int(part) for part in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated episode numbers, got {text!r}"
        ) from None
    if any(v < 0 for v in values):
        raise argparse.ArgumentTypeError(f"episode numbers start at 0, got {text!r}")
    return values


def _typed(kind: type, text: str) -> Any:
    try:
        return kind(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {kind.__name__}, got {text!r}") from None


def _field_type(owner: type, name: str) -> Any:
    hint = get_type_hints(owner)[name]
    if get_origin(hint) is not None and type(None) in get_args(hint):
        hint = next(a for a in get_args(hint) if a is not type(None))
    return hint


def add_config_arguments(parser: argparse.ArgumentParser) -> None:
    """One flag per leaf field of TrainConfig, generated from the config schema itself."""
    owners = _owners()
    groups: dict[str, argparse._ArgumentGroup] = {}
    for dotted, f in leaf_fields():
        section = dotted.rpartition(".")[0] or "run"
        group = groups.setdefault(section, parser.add_argument_group(section))
        meta = f.metadata
        kind = _field_type(owners[section], f.name)
        default_text = "" if f.default is None else f" (default: {f.default})"
        if kind is bool:
            action = "store_false" if meta.get("negate") else "store_true"
            group.add_argument(
                meta["flag"], dest=dotted, action=action, default=None, help=meta["help"]
            )
            continue
        kwargs: dict[str, Any] = {
            "dest": dotted,
            "default": None,
            "help": meta["help"] + default_text,
        }
        if "choices" in meta:
            kwargs["choices"] = meta["choices"]
        elif kind in (int, float):
            kwargs["type"] = lambda text, k=kind: _typed(k, text)
            kwargs["metavar"] = kind.__name__.upper()
        group.add_argument(meta["flag"], **kwargs)
        if dotted == "env.pogema.map":
            group.add_argument(
                "--pogema-map-name",
                default=None,
                metavar="NAME",
                help="a map of POGEMA's grid registry (pogema.grid_registry), by name: the run's "
                "config holds the map itself",
            )


def _owners() -> dict[str, type]:
    owners: dict[str, type] = {"run": TrainConfig}
    for dotted, _ in leaf_fields():
        section = dotted.rpartition(".")[0]
        if section:
            owners[section] = section_type(section)
    return owners


def config_from_args(args: argparse.Namespace) -> TrainConfig:
    """Build (and validate) the config from parsed flags; unset flags keep the defaults.
    ``--pogema-map-name`` becomes the map itself (``env.pogema.map``)."""
    changes = {
        dotted: getattr(args, dotted)
        for dotted, _ in leaf_fields()
        if getattr(args, dotted) is not None
    }
    map_name = getattr(args, "pogema_map_name", None)
    if map_name is not None:
        if "env.pogema.map" in changes:
            raise ValueError("--pogema-map-name and --pogema-map each give the map: use one")
        from d2cbrl.env.pogema import registered_map

        changes["env.pogema.map"] = registered_map(map_name)
    if changes.get("device", "cpu") != "cpu":  # auto → cpu or cuda; cuda must exist (asks torch)
        from d2cbrl.rl.device import resolve_device

        changes["device"] = resolve_device(changes["device"]).type
    return TrainConfig().replace(**changes)


def _build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="d2cbrl",
        description="D²CBRL-DQN: distributed case-based reasoning + DQN for decentralized MARL.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    train = sub.add_parser(
        "train",
        help="train one run (IDQN, DQN_Sh(CBR) or D²CBRL-DQN)",
        description="Train one run and write <out>/<run_id>/{config.json, episodes.csv, "
        "summary.json}. A finished run is not redone; --resume continues a killed one.",
    )
    train.set_defaults(subparser=train)  # so that errors read "d2cbrl train: error: …"
    add_config_arguments(train)
    out = train.add_argument_group("output")
    out.add_argument(
        "--out", type=Path, default=Path("runs"), help="results folder (default: runs)"
    )
    out.add_argument(
        "--checkpoint-every",
        type=_positive_int,
        default=None,
        metavar="K",
        help="save a resumable checkpoint every K episodes",
    )
    out.add_argument(
        "--resume", action="store_true", help="continue from the run's last checkpoint"
    )
    out.add_argument(
        "--allow-dirty",
        action="store_true",
        help="train a paper-profile run from a source tree that differs from its git commit "
        "(the run records the commit with '+dirty' and the SHA-256 of the diff)",
    )
    out.add_argument("--threads", type=_positive_int, default=1, help="torch threads (default: 1)")
    out.add_argument("--gif", type=Path, default=None, help="also render the final policy to GIF")
    out.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    out.add_argument(
        "--record-episodes",
        type=_episode_list,
        default=(),
        metavar="E,…",
        help="render these episodes (0-based, comma-separated) as they are trained: a GIF and a "
        "step-by-step CSV each in <out>/<run_id>/recordings/; the results do not change",
    )
    out.add_argument(
        "--tensorboard",
        type=Path,
        default=None,
        metavar="DIR",
        help="also write per-agent and team scalars of every episode to DIR/<run_id>/ for "
        "TensorBoard (pip install 'd2cbrl[tensorboard]')",
    )

    render = sub.add_parser(
        "render",
        help="write a GIF of an episode",
        description="Render episodes to a GIF: a random policy on a fresh ShiftGrid, or, with "
        "--run, the final (greedy: case, else argmax Q) policy of a finished training run.",
    )
    render.set_defaults(subparser=render)
    render.add_argument("--run", type=Path, default=None, help="a finished run folder")
    render.add_argument("--episodes", type=_positive_int, default=1, help="episodes to render")
    render.add_argument("--out", type=Path, default=Path("episode.gif"), help="GIF path")
    render.add_argument("--seed", type=int, default=0, help="seed (random policy only)")
    render.add_argument("--grid", type=_positive_int, default=30, help="grid side (random only)")
    render.add_argument("--agents", type=_positive_int, default=2, help="agents (random only)")
    render.add_argument("--fps", type=_positive_int, default=8, help="frames per second")

    # The experiment and report layers add their own subcommands.
    from d2cbrl.experiments.command import register as register_sweep
    from d2cbrl.report.command import register as register_report

    register_sweep(sub)
    register_report(sub)
    return parser


def _cmd_train(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    try:
        config = config_from_args(args)
        from d2cbrl.recording import check_frames, check_record_episodes

        if check_record_episodes(args.record_episodes, config.episodes):
            check_frames(config.env, "--record-episodes")
        if args.gif is not None:
            check_frames(config.env, "--gif")
    except ValueError as error:
        parser.error(str(error))
    if not args.allow_dirty:
        from d2cbrl.experiments.command import paper_profile_experiment, require_clean_source

        experiment = paper_profile_experiment(config)
        if experiment is not None:
            require_clean_source(parser, f"this is a run of {experiment} at the paper profile")
    if args.tensorboard is not None:
        from d2cbrl.monitor import require_tensorboard

        try:
            require_tensorboard()
        except ImportError as error:
            parser.error(str(error))
    from d2cbrl.training import train

    try:
        result = train(
            config,
            out_dir=args.out,
            checkpoint_every=args.checkpoint_every,
            resume=args.resume,
            progress=not args.no_progress,
            threads=args.threads,
            tensorboard=args.tensorboard,
            record_episodes=args.record_episodes,
        )
    except ValueError as error:  # bad files (a corrupt checkpoint, another run's folder, …)
        print(f"d2cbrl train: error: {error}", file=sys.stderr)
        return 1
    print(f"run folder: {result.run_dir}")
    print(json.dumps(result.summary, indent=2, sort_keys=True))
    if args.gif is not None:
        from d2cbrl.gifs import render_run

        render_run(result.run_dir, args.gif, episodes=1)
        print(f"wrote {args.gif}")
    return 0


def _cmd_render(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from d2cbrl.gifs import render_random, render_run

    try:
        if args.run is not None:
            render_run(args.run, args.out, episodes=args.episodes, fps=args.fps)
        else:
            render_random(
                args.out,
                episodes=args.episodes,
                seed=args.seed,
                grid_size=args.grid,
                n_agents=args.agents,
                fps=args.fps,
            )
    except ValueError as error:
        parser.error(str(error))
    print(f"wrote {args.out}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``d2cbrl`` console script. Output piped into a reader that stops
    early (``d2cbrl sweep --list | head``) ends the command quietly, as other tools do."""
    try:
        return _main(argv)
    except BrokenPipeError:
        # What Python's documentation advises: no second error when stdout is flushed at exit.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1


def _main(argv: Sequence[str] | None) -> int:
    parser = _build_parser()
    args, extra = parser.parse_known_args(argv)
    if extra:  # named by the subcommand that got them ("d2cbrl report: error: …")
        getattr(args, "subparser", parser).error(f"unrecognized arguments: {' '.join(extra)}")
    if not getattr(args, "native_kernels", None):
        kernels.pin()  # before anything imports torch: the same bytes on every CPU
    if args.command == "train":
        return _cmd_train(args, args.subparser)
    if args.command == "render":
        return _cmd_render(args, args.subparser)
    return int(args.handler(args, parser))  # set by the registered subcommands


if __name__ == "__main__":
    sys.exit(main())
