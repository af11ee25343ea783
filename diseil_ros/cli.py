"""``diseil``: the command-line entry point (one subcommand per job; ``diseil CMD --help``)."""
from __future__ import annotations

import argparse
import os
import json
import sys
from pathlib import Path
from typing import Any
from collections.abc import Sequence

import yaml

from diseil_ros.config import ConfigError, load_config
from diseil_ros.paths import default_run_dir


def _common(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--task", default="gridworld",
                        help="gridworld, pusht, lift, door or wipe (default gridworld)")
    parser.add_argument("--obs", choices=["state", "image"], default=None,
                        help="what the policy observes (default: the task config's)")
    parser.add_argument("--config", type=Path, default=None,
                        help="YAML run config (default: config/<task>.yaml)")
    parser.add_argument("--seed", type=int, default=None,
                        help="the run's seed (default: the config's, 0 as shipped)")
    parser.add_argument("--set", dest="settings", action="append", default=[],
                        metavar="KEY=VALUE",
                        help="override one config value, e.g. reasoning.base_url=http://h:8000/v1 "
                             "(repeatable; VALUE is read as YAML)")


def _settings(args: argparse.Namespace) -> dict[str, Any]:
    """The --set KEY=VALUE overrides as a nested mapping."""
    out: dict[str, Any] = {}
    for setting in getattr(args, "settings", []):
        key, sep, text = setting.partition("=")
        if not sep or not key:
            raise ConfigError(f"--set takes KEY=VALUE, got {setting!r}")
        node = out
        *parents, leaf = key.split(".")
        for part in parents:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise ConfigError(f"--set {key}: {part} is not a section")
        try:
            node[leaf] = yaml.safe_load(text) if text else ""
        except yaml.YAMLError as err:
            problem = getattr(err, "problem", None) or str(err).splitlines()[0]
            raise ConfigError(f"--set {key}: {text!r} is not a YAML value ({problem})") from None
    return out


def writable_run_dir(out: Path) -> Path:
    """Check before any work that ``out`` can hold this run: a folder (made if missing)
    this process may write, and not the folder of an earlier run."""
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {out} is a file, not a folder")
    for parent in out.parents:
        if parent.exists():
            if not parent.is_dir():
                raise ConfigError(f"--out {out}: {parent} is a file, not a folder")
            break
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ConfigError(f"--out {out} cannot be created: {err.strerror}") from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise ConfigError(f"--out {out} is not writable")
    if (out / "summary.json").exists() or any(out.glob("round_*")):
        raise ConfigError(f"{out} already holds a run; choose a new output folder, or continue "
                          f"that run with: diseil run --resume {out}")
    return out


def _overrides(args: argparse.Namespace, names: Sequence[str]) -> dict[str, Any]:
    out: dict[str, Any] = {"task": args.task, **_settings(args)}
    for name in names:
        value = getattr(args, name, None)
        if value is not None:
            out[name] = value
    return out


EXAMPLES = """examples:
  diseil run --task gridworld --obs state --method diseil --budget 20 --seed 0 --out DIR
  diseil run --in-process --task lift --budget 2 --out DIR      (no node graph)
  diseil replay DIR --out summary.json
  diseil render DIR --round 3 --episode 17 --out failure.gif
  diseil report DIR                                            (a run, or a bench folder)
  diseil bench --task gridworld --obs state,image --seeds 9 --out results/bench
  diseil sweep-d0 --task gridworld --obs state
"""


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="diseil", epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter,
        description="DISEIL as a ROS 2 teaching station: run, replay, render and report "
                    "interactive imitation-learning runs.")
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="run Algorithm 1 and write DIR/summary.json")
    _common(run)
    run.add_argument("--method", default=None,
                     help="diseil, a baseline (safedagger, dropoutdagger, ensembledagger, "
                          "thriftydagger, stagger, diffdagger), a control (a2-random, "
                          "a3-greedy, a8-fallback, ...) or a knockout (default: the config's, "
                          "diseil as shipped)")
    run.add_argument("--budget", type=int, default=None,
                     help="the budget beyond D0, in the config's budget_unit (demonstrations as "
                          "shipped; default: the config's)")
    run.add_argument("--out", type=Path, default=None, help="output folder (default bags/<run_id>)")
    run.add_argument("--in-process", action="store_true",
                     help="run the loop in this process (no ROS graph)")
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    run.add_argument("--attach", action="store_true",
                     help="use nodes already running on this ROS domain instead of starting them")
    run.add_argument("--namespace", type=ros_namespace, default=None, metavar="NS",
                     help="the station's ROS namespace, e.g. /station_a: its nodes, topics and "
                          "services move under it, so stations in different namespaces share "
                          "a ROS domain (default /; a resumed run keeps its own)")
    run.add_argument("--resume", type=Path, default=None, metavar="DIR",
                     help="continue the interrupted or crashed run in DIR from its bags, with "
                          "its own config and seed, the way it was run (graph or in process)")

    replay = sub.add_parser("replay", help="rebuild a run's summary.json from its bags alone")
    replay.add_argument("run_dir", type=Path)
    replay.add_argument("--out", type=Path, default=None,
                        help="where to write the summary (default: print it)")

    bench = sub.add_parser("bench", help="run a grid of methods and seeds, then aggregate")
    csv = lambda cast: (lambda text: [cast(v) for v in text.split(",") if v])  # noqa: E731
    bench.add_argument("--task", type=csv(str), default=["gridworld"],
                       help="comma-separated tasks: gridworld, pusht, lift, door, wipe "
                            "(default gridworld)")
    bench.add_argument("--obs", type=csv(str), default=["state"],
                       help="comma-separated observations: state, image (default state)")
    bench.add_argument("--methods", default="all",
                       help="comma-separated method names, 'all' (every method for the task "
                            "that needs no model server) or 'models' (those that do)")
    bench.add_argument("--seeds", type=int, default=9, help="seeds 0..N-1 per cell (default 9)")
    bench.add_argument("--budget", type=csv(int), default=[20],
                       help="comma-separated budgets, e.g. 10,20,40 (default 20)")
    bench.add_argument("--jobs", type=int, default=2,
                       help="runs at once, one process each (default 2)")
    bench.add_argument("--out", type=Path, required=True,
                       help="the bench folder: runs/, results.json, tables, figures")
    bench.add_argument("--graph", action="store_true",
                       help="run every job through the ROS 2 node graph (one domain per "
                            "running job) instead of in process")
    bench.add_argument("--ray", metavar="ADDRESS", default=None,
                       help="run each job as a Ray task on the cluster at ADDRESS (host:port "
                            "of its head, or 'auto': the cluster this machine is in) instead "
                            "of on --jobs local processes; every node needs diseil_ros")
    bench.add_argument("--ray-cpus", type=float, default=None,
                       help="CPUs each Ray job holds (default 1, or 2 with --graph)")
    bench.add_argument("--ray-gpus", type=float, default=0.0,
                       help="GPUs each Ray job holds, e.g. 0.25 to share one GPU among four "
                            "jobs (default 0: the job sees no GPU)")
    bench.add_argument("--aggregate-only", action="store_true",
                       help="run nothing; aggregate the runs of the grid that have finished")
    bench.add_argument("--set", dest="settings", action="append", default=[], metavar="KEY=VALUE",
                       help="override one config value in every run, e.g. heldout_limit=50 "
                            "(repeatable; VALUE is read as YAML)")

    expert = sub.add_parser("expert-eval", help="success rate of the task's scripted expert")
    expert.add_argument("--task", required=True, help="lift, door, wipe or pusht")
    expert.add_argument("--episodes", type=int, default=100,
                        help="held-out starts (or takeovers) to try (default 100)")
    expert.add_argument("--takeover", action="store_true",
                        help="start the expert from anchored mid-episode states reached by "
                             "random perturbation of held-out starts")
    expert.add_argument("--seed", type=int, default=0,
                        help="seed of the takeover perturbations (default 0)")

    teach = sub.add_parser("teach", help="serve the teacher station: a web page on 127.0.0.1 "
                                         "that answers a run's requests (--set expert=teacher)")
    teach.add_argument("--port", type=int, default=8765, help="port on 127.0.0.1 (default 8765)")
    teach.add_argument("--teacher", default="person", help="the name the demonstrations record")
    teach.add_argument("--namespace", type=ros_namespace, default="/", metavar="NS",
                       help="the namespace of the station to teach (its run's --namespace; "
                            "default /)")
    teach.add_argument("--rate", type=float, default=20.0,
                       help="robot tasks: control steps per second while a key is held "
                            "(default 20, the simulator's control rate)")

    render = sub.add_parser("render", help="animate a recorded failure or demonstration "
                                           "(GIF or MP4) from its round's bag alone")
    render.add_argument("run_dir", type=Path)
    render.add_argument("--round", dest="round_index", type=int, required=True,
                        help="the round whose bag holds the episode (0: D0)")
    render.add_argument("--episode", type=int, default=None,
                        help="the failure's episode id; with --demonstration, which of the "
                             "round's demonstrations (default 0)")
    render.add_argument("--demonstration", action="store_true",
                        help="render the round's demonstration instead of a failure")
    render.add_argument("--out", type=Path, default=None,
                        help="a .gif or .mp4 (default RUN_DIR/render/round_NNN_....gif)")
    render.add_argument("--fps", type=float, default=10.0, help="frames per second (default 10)")
    render.add_argument("--stride", type=int, default=1,
                        help="render every N-th step (t* and the last step always; default 1)")

    report = sub.add_parser("report", help="one self-contained HTML report of a run (from its "
                                           "bags alone) or of a bench (its results beside the "
                                           "paper's)")
    report.add_argument("folder", type=Path, help="a run folder (round_NNN bags) or a bench "
                                                  "folder (results.json)")
    report.add_argument("--out", type=Path, default=None,
                        help="the HTML file (default FOLDER/report.html)")

    sweep = sub.add_parser("sweep-d0", help="behaviour-cloning sweep that picks |D0|")
    _common(sweep)
    sweep.add_argument("--seeds", type=int, default=3, help="seeds per size (default 3)")
    sweep.add_argument("--target", type=float, default=0.5,
                       help="the validation success |D0| should give (default 0.5; the band "
                            "is ±0.25 around it)")
    sweep.add_argument("--sizes", type=lambda s: tuple(int(v) for v in s.split(",")), default=None,
                       help="comma-separated prefix sizes")
    sweep.add_argument("--jobs", type=int, default=1, help="seeds swept at once, one process each")
    sweep.add_argument("--out", type=Path, default=None, help="also write the sweep as JSON")

    profile = sub.add_parser("dds-profile", help="the Fast DDS profile for this host of a node "
                                                 "graph split across hosts (README, Across hosts)")
    profile.add_argument("--host", required=True, help="this host's IPv4 address")
    profile.add_argument("--hosts", type=csv(str), required=True,
                         help="comma-separated IPv4 addresses of every host of the graph")
    profile.add_argument("--out", type=Path, default=None, help="write it here (default: print)")
    return parser


def ros_namespace(text: str) -> str:
    """A ROS namespace as rcl accepts one: absolute, tokens of letters, digits and _."""
    import re

    if text != "/" and not re.fullmatch(r"(/[A-Za-z_][A-Za-z0-9_]*)+", text):
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a ROS namespace (absolute, e.g. /station_a; tokens of letters, "
            "digits and _, not starting with a digit)")
    return text


def _run(args: argparse.Namespace) -> int:
    if args.resume is not None:
        return _resume(args)
    cfg = load_config(args.config, task=args.task,
                      overrides=_overrides(args, ["obs", "method", "budget", "seed"]))
    out = writable_run_dir(Path(args.out or default_run_dir(cfg)))
    if args.in_process:  # torch: not for the graph's coordinator
        from diseil_ros.nodes.in_process_run import run_in_process_recorded

        summary = run_in_process_recorded(cfg, out, progress=not args.no_progress)
    else:
        from diseil_ros.nodes.coordinator import run_graph

        summary = run_graph(cfg, out, attach=args.attach, namespace=args.namespace or "/",
                            progress=not args.no_progress)
    _print_result(summary, out)
    return 0


def _resume(args: argparse.Namespace) -> int:
    """Continue a run the way it was run: in process when its manifest says so (or with
    --in-process), through the graph otherwise."""
    out = args.resume
    if not out.is_dir():
        raise ConfigError(f"--resume {out}: no such run folder")
    try:
        manifest = json.loads((out / "manifest.json").read_text())
        started_by, namespace = manifest.get("nodes_started_by"), manifest.get("namespace", "/")
    except (OSError, ValueError, AttributeError):
        started_by, namespace = None, "/"
    cfg = load_config(args.config, task=args.task)
    if args.in_process or started_by == "in-process":
        from diseil_ros.nodes.in_process_run import run_in_process_recorded

        summary = run_in_process_recorded(cfg, out, resume=True, progress=not args.no_progress)
    else:
        from diseil_ros.nodes.coordinator import run_graph

        summary = run_graph(cfg, out, attach=args.attach, resume=True,
                            namespace=args.namespace or namespace, progress=not args.no_progress)
    _print_result(summary, out)
    return 0


def _print_result(summary: dict[str, Any], out: Path) -> None:
    print(f"initial SR {summary['initial_success_rate']:.3f} -> final SR "
          f"{summary['final_success_rate']:.3f} after {summary['demonstrations_used']} "
          f"demonstrations in {summary['wall_seconds']:.1f} s")
    print(out)


def _teach(args: argparse.Namespace) -> int:
    import secrets

    from diseil_ros.nodes.station import run_station

    if not 1 <= args.port <= 65535:
        raise ConfigError(f"--port must be in 1..65535, got {args.port}")
    if not 1.0 <= args.rate <= 100.0:
        raise ConfigError(f"--rate must be in 1..100 steps per second, got {args.rate}")
    run_station(args.port, secrets.token_urlsafe(16), teacher=args.teacher, rate_hz=args.rate,
                namespace=args.namespace)
    return 0


def _sweep(args: argparse.Namespace) -> int:
    from diseil_ros.runner.sweep import DEFAULT_SIZES, sweep_d0

    cfg = load_config(args.config, task=args.task, overrides=_overrides(args, ["obs", "seed"]))
    result = sweep_d0(cfg, args.sizes or DEFAULT_SIZES, seeds=args.seeds, target=args.target,
                      jobs=args.jobs, progress=True)
    for size, rate in zip(result.sizes, result.success_rates):
        print(f"|D0|={size:4d}  validation SR {rate:.3f}")
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps({**result.__dict__, "in_band": result.in_band}, indent=2) + "\n")
    if not result.in_band:
        print(f"warning: no size puts {cfg.task} in the starting-competence band "
              f"({100 * (result.target - result.BAND_HALF_WIDTH):.0f}-"
              f"{100 * (result.target + result.BAND_HALF_WIDTH):.0f} %): the closest, "
              f"|D0| = {result.chosen}, reaches {100 * result.chosen_success_rate:.1f} %; try "
              "larger sizes or a stronger learner", file=sys.stderr)
    print(f"chosen |D0| = {result.chosen}")
    return 0


def _replay(args: argparse.Namespace) -> int:
    from diseil_ros.recording.replay import summary_from_run
    from diseil_ros.runner.summary import write_summary_file

    summary = summary_from_run(args.run_dir)
    if args.out is None:
        print(json.dumps(summary, indent=2))
    else:
        print(write_summary_file(summary, args.out))
    return 0


def _render(args: argparse.Namespace) -> int:
    from diseil_ros.analysis.render import render_recorded

    print(render_recorded(args.run_dir, args.round_index, args.episode, args.demonstration,
                          args.out, args.fps, args.stride))
    return 0


def _dds_profile(args: argparse.Namespace) -> int:
    from diseil_ros.nodes.dds_profile import hosts_profile

    text = hosts_profile(args.host, args.hosts)
    if args.out is None:
        print(text, end="")
    else:
        args.out.write_text(text)
        print(f"export FASTRTPS_DEFAULT_PROFILES_FILE={args.out.resolve()} "
              "ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT ROS_DOMAIN_ID=<one id on every host>")
    return 0


def _report(args: argparse.Namespace) -> int:
    folder = args.folder
    if (folder / "results.json").is_file():
        from diseil_ros.analysis.bench_report import write_bench_report

        print(write_bench_report(folder, args.out))
    elif any(folder.glob("round_*")):
        from diseil_ros.analysis.run_report import write_run_report

        print(write_run_report(folder, args.out))
    else:
        raise ConfigError(f"{folder} is neither a run folder (round_NNN bags) nor a bench "
                          "folder (results.json)")
    return 0


def _expert_eval(args: argparse.Namespace) -> int:
    from diseil_ros.runner.expert_eval import evaluate_expert
    from diseil_ros.tasks import make_task

    if args.episodes < 1:
        raise ConfigError("--episodes must be >= 1")
    result = evaluate_expert(make_task(args.task), args.episodes, args.takeover, args.seed)
    print(f"{args.task}: {result.successes}/{result.episodes} "
          f"{'takeovers' if result.takeover else 'held-out starts'}, "
          f"{result.mean_steps:.1f} expert steps on average")
    print(f"success_rate={result.success_rate:.4f}")
    return 0


def _bench(args: argparse.Namespace) -> int:
    from diseil_ros.acquisition import methods_for
    from diseil_ros.acquisition.registry import needs_models
    from diseil_ros.analysis.bench import grid, run_bench

    def named(task: str) -> list[str]:
        if args.methods in ("all", "models"):
            return [m for m in methods_for(task, with_models=args.methods == "models")
                    if args.methods == "all" or needs_models(m)]
        return args.methods.split(",")
    for task in args.task:  # an unknown task is named here, before any run starts
        load_config(task=task)
    methods = {t: named(t) for t in args.task}
    jobs = [job for t in args.task
            for job in grid([t], args.obs, methods[t], args.seeds, args.budget)]
    ray_cpus = args.ray_cpus if args.ray_cpus is not None else 2.0 if args.graph else 1.0
    run_bench(jobs, args.out, workers=args.jobs, overrides=_settings(args),
              aggregate_only=args.aggregate_only, graph=args.graph, ray=args.ray,
              ray_cpus=ray_cpus, ray_gpus=args.ray_gpus)
    print(args.out / "table.md")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    commands = {"run": _run, "sweep-d0": _sweep, "replay": _replay, "bench": _bench,
                "expert-eval": _expert_eval, "teach": _teach, "render": _render,
                "report": _report, "dds-profile": _dds_profile}
    try:
        return commands[args.command](args)
    except KeyboardInterrupt:
        print("diseil: interrupted; every node this run started was stopped", file=sys.stderr)
        return 130
    except (ConfigError, ValueError, FileNotFoundError, RuntimeError) as err:
        print(f"diseil: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
