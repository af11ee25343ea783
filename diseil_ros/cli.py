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

from diseil_ros.cli_parser import build_parser
from diseil_ros.config import ConfigError, claimed_port, load_config
from diseil_ros.paths import default_run_dir
from diseil_ros.runner.summary import print_outcome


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
    out: dict[str, Any] = {"task": args.task or "gridworld", **_settings(args)}
    for name in names:
        value = getattr(args, name, None)
        if value is not None:
            out[name] = value
    return out


def _run(args: argparse.Namespace) -> int:
    if args.resume is not None:
        return _resume(args)
    cfg = load_config(args.config, task=args.task or "gridworld",
                      overrides=_overrides(args, ["obs", "method", "budget", "seed"]))
    out = writable_run_dir(Path(args.out or default_run_dir(cfg)))
    if args.in_process:  # torch: not for the graph's coordinator
        from diseil_ros.run.in_process import run_in_process_recorded

        summary = run_in_process_recorded(cfg, out, progress=not args.no_progress)
    else:
        from diseil_ros.graph.coordinator import run_graph

        summary = run_graph(cfg, out, attach=args.attach, namespace=args.namespace or "/",
                            progress=not args.no_progress)
    print_outcome(summary, out)
    return 0


def _resume(args: argparse.Namespace) -> int:
    """Continue a run the way it was run: in process when its manifest says so (or with
    --in-process), through the graph otherwise."""
    out = args.resume
    if not out.is_dir():
        raise ConfigError(f"--resume {out}: no such run folder")
    given = [f"--{name}" for name in ("task", "obs", "method", "budget", "seed", "config")
             if getattr(args, name) is not None] + (["--set"] if args.settings else []) + \
        (["--out"] if args.out is not None else [])
    if given:
        raise ConfigError(f"--resume continues {out} with the run's own settings; "
                          f"{', '.join(given)} would be ignored, so leave them out")
    try:
        manifest = json.loads((out / "manifest.json").read_text())
        started_by, namespace = manifest.get("nodes_started_by"), manifest.get("namespace", "/")
    except (OSError, ValueError, AttributeError):
        manifest, started_by, namespace = {}, None, "/"
    ended = manifest.get("ended")
    if isinstance(ended, dict) and ended.get("status") == "completed" \
            and (out / "summary.json").is_file():
        from diseil_ros.core.records import RunSummary, read_summary

        summary = RunSummary.model_validate(read_summary((out / "summary.json").read_text(),
                                                         str(out / "summary.json")))
        print(f"{out}: the run already finished; nothing to resume", file=sys.stderr)
        print_outcome(summary, out)
        return 0
    cfg = load_config(task="gridworld")  # replaced by the run's own config, read from its bags
    if args.in_process or started_by == "in-process":
        from diseil_ros.run.in_process import run_in_process_recorded

        summary = run_in_process_recorded(cfg, out, resume=True, progress=not args.no_progress)
    else:
        from diseil_ros.graph.coordinator import run_graph

        summary = run_graph(cfg, out, attach=args.attach, resume=True,
                            namespace=args.namespace or namespace, progress=not args.no_progress)
    print_outcome(summary, out)
    return 0


def _teach(args: argparse.Namespace) -> int:
    from diseil_ros.nodes import validate
    from diseil_ros.nodes.teacher_key import page_token, teacher_key
    from diseil_ros.nodes.station_server import run_station

    try:
        validate.teacher_name(args.teacher)
    except ValueError as err:
        raise ConfigError(f"--teacher: {err}") from None
    if not 1 <= args.port <= 65535:
        raise ConfigError(f"--port must be in 1..65535, got {args.port}")
    if not 1.0 <= args.rate <= 100.0:
        raise ConfigError(f"--rate must be in 1..100 steps per second, got {args.rate}")
    try:
        token = page_token(teacher_key())  # the same after a restart: open tabs reconnect
    except ValueError as err:
        raise ConfigError(str(err)) from None
    run_station(args.port, token, teacher=args.teacher, rate_hz=args.rate,
                namespace=args.namespace)
    return 0


def _sweep(args: argparse.Namespace) -> int:
    from diseil_ros.runner.sweep import DEFAULT_SIZES, sweep_d0

    cfg = load_config(args.config, task=args.task, overrides=_overrides(args, ["obs", "seed"]))
    result = sweep_d0(cfg, args.sizes or DEFAULT_SIZES, seeds=args.seeds, target=args.target,
                      jobs=args.jobs, progress=True)
    for size, rate, error, train in zip(result.sizes, result.success_rates,
                                        result.training_error or [], result.training_success or []):
        print(f"|D0|={size:4d}  validation SR {rate:.3f}  training: action error {error:.3f}, "
              f"SR from training starts {train:.3f}")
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
        print(json.dumps(summary.model_dump(mode="json"), indent=2))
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


def _serve_model(args: argparse.Namespace) -> int:
    import time

    from diseil_ros.reasoning.local_server import LocalModelServer

    if not 1 <= args.port <= 65535:
        raise ConfigError(f"--port must be in 1..65535, got {args.port}")
    if args.threads < 1 or args.context < 512:
        raise ConfigError("--threads must be >= 1 and --context >= 512")
    if args.gguf is not None and not args.gguf.is_file():
        raise ConfigError(f"{args.gguf}: no such GGUF file")
    claimed_port(args.port).close()  # said now, not after the model has loaded
    server = LocalModelServer(args.port, args.threads, args.context, model=args.gguf)
    print(f"serve-model: loading {args.gguf or 'SmolLM2-135M-Instruct'} ...", file=sys.stderr,
          flush=True)
    with server as base_url:
        print(f"serve-model: {base_url} serves {server.alias}; for a run with the reasoning "
              "stack (e.g. --method diseil-llm), add:", file=sys.stderr, flush=True)
        print(" ".join(f"--set {s}" for s in server.settings()), flush=True)
        while server.process is not None and server.process.poll() is None:
            time.sleep(0.5)
        raise RuntimeError(f"the model server exited with code {server.process.returncode}"
                           if server.process is not None else "the model server stopped")
    return 0


def _export(args: argparse.Namespace) -> int:
    from diseil_ros.analysis.export import export_run

    print(export_run(args.run_dir, args.fmt, args.out, images=not args.no_images))
    return 0


def _report(args: argparse.Namespace) -> int:
    folder = args.folder
    if args.out is not None and not args.out.parent.is_dir():
        raise ConfigError(f"--out {args.out}: the folder {args.out.parent} does not exist; "
                          "the report is written into an existing folder")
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
    result = evaluate_expert(make_task(args.task), args.episodes, args.takeover, args.seed,
                             progress=True)
    print(f"{args.task}: {result.successes}/{result.episodes} "
          f"{'takeovers' if result.takeover else 'held-out starts'}, "
          f"{result.mean_steps:.1f} expert steps on average")
    print(f"success_rate={result.success_rate:.4f}")
    return 0


def _bench(args: argparse.Namespace) -> int:
    from diseil_ros.acquisition import methods_for
    from diseil_ros.acquisition.registry import needs_models
    from diseil_ros.analysis.bench import run_bench
    from diseil_ros.analysis.bench_jobs import grid

    def named(task: str) -> list[str]:
        if args.methods in ("all", "models"):
            return [m for m in methods_for(task, with_models=args.methods == "models")
                    if args.methods == "all" or needs_models(m)]
        return args.methods.split(",")
    for task in args.task:  # an unknown task is named here, before any run starts
        load_config(task=task)
    methods = {t: named(t) for t in args.task}
    jobs = [job for t in args.task
            for job in grid([t], args.obs, methods[t], args.seeds, args.budget,
                            first_seed=args.first_seed)]
    ray_cpus = args.ray_cpus if args.ray_cpus is not None else 2.0 if args.graph else 1.0
    run_bench(jobs, args.out, workers=args.jobs, overrides=_settings(args),
              aggregate_only=args.aggregate_only, graph=args.graph, ray=args.ray,
              ray_cpus=ray_cpus, ray_gpus=args.ray_gpus)
    print(args.out / "table.md")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    commands = {"run": _run, "sweep-d0": _sweep, "replay": _replay, "bench": _bench,
                "expert-eval": _expert_eval, "teach": _teach, "render": _render,
                "report": _report, "export": _export, "dds-profile": _dds_profile,
                "serve-model": _serve_model}
    from diseil_ros.run.termination import interrupt_on_sigterm, report_interrupted

    interrupt_on_sigterm()
    try:
        return commands[args.command](args)
    except KeyboardInterrupt as err:
        return report_interrupted("diseil", err, "every node this run started was stopped")
    except (ConfigError, ValueError, FileNotFoundError, RuntimeError) as err:
        print(f"diseil: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
