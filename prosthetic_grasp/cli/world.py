"""Commands about the world itself: watch a scripted policy (`rollout`), record its demonstrations (`demos`), list
the objects (`objects`), check a hand (`hand check`), and report the machine (`doctor`)."""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys

from prosthetic_grasp.cli.common import (
    UsageError,
    add_env_flags,
    add_file_flags,
    check_file,
    env_options,
    make_env,
    positive_int,
)
from prosthetic_grasp.env.catalogue import catalogue_facts, catalogue_markdown
from prosthetic_grasp.env.hand_check import format_report as format_hand_report
from prosthetic_grasp.env.hand_check import hand_report
from prosthetic_grasp.env.hands import HandError
from prosthetic_grasp.experiments.datasets.demos import open_dataset, record_demos
from prosthetic_grasp.experiments.rollout import record_rollouts
from prosthetic_grasp.expert import SCRIPTED_POLICIES, scripted_policy
from prosthetic_grasp.system_info import format_report as format_system_report
from prosthetic_grasp.system_info import report as system_report


def rollout_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("rollout", help="watch a scripted policy: success rate, returns, video, frames")
    p.add_argument("--policy", choices=list(SCRIPTED_POLICIES), default="expert", help="which policy acts")
    p.add_argument("--episodes", type=positive_int, default=10, help="number of episodes")
    p.add_argument("--seed", type=int, default=0, help="seed of the first episode (then seed+1, ...)")
    add_file_flags(p, frames=True)
    add_env_flags(p, "the paper's world")
    p.set_defaults(func=_cmd_rollout)


def _cmd_rollout(args: argparse.Namespace) -> int:
    check_file("--video", args.video, (".mp4", ".gif"))
    check_file("--frames", args.frames, (".png",))
    render = args.video is not None or args.frames is not None
    env = make_env(env_options(args), render_mode="rgb_array" if render else None, camera=args.camera)
    policy = scripted_policy(args.policy, env.action_space.shape[0], seed=args.seed, hand=env.hand)
    summary, grasp_shown = record_rollouts(env, policy, args.episodes, args.seed, video=args.video,
                                           video_episodes=args.video_episodes, frames=args.frames,
                                           description=args.policy)  # fmt: skip
    env.close()
    if args.frames and not grasp_shown:
        print("no successful episode: frames show a failed one", file=sys.stderr)
    result = summary.as_dict()
    if args.json:
        print(json.dumps(result))
    else:
        print(
            f"policy {args.policy}: success rate {result['success_rate']:.1%} over {result['episodes']} episodes, "
            f"mean return {result['mean_return']:.2f}, max return {result['max_return']:.0f}"
        )
        for flag, value in (("video", args.video), ("frames", args.frames)):
            if value:
                print(f"{flag}: {value}")
    return 0


def demos_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demos", help="save scripted-expert episodes as a Minari dataset (for --expert-dataset)")
    p.add_argument("--episodes", type=positive_int, required=True, help="number of expert episodes")
    p.add_argument(
        "--out", required=True, metavar="DIR", help="datasets root; the dataset goes to DIR/prosthetic-grasp/"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the first episode (then seed+1, ...)")
    add_env_flags(p, "the paper's world")
    p.set_defaults(func=_cmd_demos)


def _cmd_demos(args: argparse.Namespace) -> int:
    if importlib.util.find_spec("minari") is None:
        raise UsageError("demos needs minari: pip install 'prosthetic-grasp[demos]'")

    options = env_options(args)
    make_env(options).close()  # a bad option fails here, before any episode
    try:
        path = record_demos(args.out, args.episodes, args.seed, options)
    except FileExistsError as exc:
        raise UsageError(str(exc)) from None
    meta = open_dataset(path).storage.metadata
    print(f"dataset {meta['dataset_id']}: {meta['total_episodes']} episodes, {meta['total_steps']} steps, "
          f"expert success rate {meta['expert_success_rate']:.1%}; files: {path}")  # fmt: skip
    print(f"train from it: prosthetic-grasp train --expert-dataset {path}")
    return 0


def objects_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("objects", help="the catalogue of objects of daily life (--objects): sizes, masses, friction",
                       description="Every item `--objects` may name (env/catalogue.py): the YCB set's number, the "
                       "primitive it is built from, its size (m), mass (kg) and friction coefficient.")  # fmt: skip
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    p.add_argument("--check", metavar="PATH", default=None,
                   help="validate a lab's catalogue file (TOML, docs/objects.md) against the limits of what a hand "
                   "can be asked to pick up, and print its items; `--objects PATH` then draws them")  # fmt: skip
    p.set_defaults(func=_cmd_objects)


def _cmd_objects(args: argparse.Namespace) -> int:
    if args.check is None:
        print(json.dumps(catalogue_facts()) if args.json else catalogue_markdown())
        return 0
    from prosthetic_grasp.env.object_files import ObjectFileError, read_object_file

    try:
        items = read_object_file(args.check)
    except ObjectFileError as exc:
        raise UsageError(str(exc)) from None
    facts = catalogue_facts(items)
    facts = {name: facts[name] | {"turns": item.turns} for name, item in items.items()}
    if args.json:
        print(json.dumps(facts))
        return 0
    print(catalogue_markdown(items))
    print(f"{args.check}: {len(items)} item(s), each within the limits (width, height, mass); draw them with "
          f"--objects {args.check}, beside built-in names with --objects ycb,{args.check}")  # fmt: skip
    return 0


def hand_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("hand", help="check a hand's model and declaration: what the task needs and what it found")
    p.add_argument("action", choices=("check",), help="check: load PATH, validate it, print what it found")
    p.add_argument("path", metavar="PATH", help="a hand declaration (hand.toml), its folder, or ours / authors")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    p.set_defaults(func=_cmd_hand)


def _cmd_hand(args: argparse.Namespace) -> int:
    try:
        report = hand_report(args.path)
    except HandError as exc:
        raise UsageError(str(exc)) from None
    print(json.dumps(report) if args.json else format_hand_report(report))
    return 0


def doctor_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("doctor", help="what a bug report needs: versions, rendering backend, CPU (bf16, cores)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    p.add_argument("--no-render", action="store_true", help="skip the rendering check (a child process)")
    p.set_defaults(func=_cmd_doctor)


def _cmd_doctor(args: argparse.Namespace) -> int:
    r = system_report(render=not args.no_render)
    print(json.dumps(r) if args.json else format_system_report(r))
    return 0
