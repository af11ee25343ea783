"""The ``diseil`` command line's arguments: one subparser per subcommand (``cli`` runs them)."""
from __future__ import annotations

import argparse
from pathlib import Path


def given_path(text: str) -> Path:
    """A path argument; an empty one (``--out ''``) would mean the current folder, unsaid."""
    if not text.strip():
        raise argparse.ArgumentTypeError("an empty path; name a folder or a file")
    return Path(text)


def _common(parser: argparse.ArgumentParser, task_default: str | None = "gridworld") -> None:
    parser.add_argument("--task", default=task_default,
                        help="gridworld, pusht, pusht_full, lift, door or wipe (default gridworld)")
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


def ros_namespace(text: str) -> str:
    """A ROS namespace as rcl accepts one: absolute, tokens of letters, digits and _."""
    import re

    if text != "/" and not re.fullmatch(r"(/[A-Za-z_][A-Za-z0-9_]*)+", text):
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a ROS namespace (absolute, e.g. /station_a; tokens of letters, "
            "digits and _, not starting with a digit)")
    return text


EXAMPLES = """examples:
  diseil run --task gridworld --obs state --method diseil --budget 20 --seed 0 --out DIR
  diseil run --in-process --task lift --budget 2 --out DIR      (no node graph)
  diseil replay DIR --out summary.json
  diseil render DIR --round 3 --episode 17 --out failure.gif
  diseil report DIR                                            (a run, or a bench folder)
  diseil bench --task gridworld --obs state,image --seeds 9 --out results/bench
  diseil sweep-d0 --task gridworld --obs state
"""


def seed_number(text: str) -> int:
    value = int(text)
    if not 0 <= value <= 2**31 - 1:
        raise argparse.ArgumentTypeError(f"a seed lies in [0, 2^31 - 1], got {value}")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="diseil", epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter,
        description="DISEIL as a ROS 2 teaching station: run, replay, render and report "
                    "interactive imitation-learning runs.")
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="run Algorithm 1 and write DIR/summary.json")
    _common(run, task_default=None)  # None: --resume can tell a given --task
    run.add_argument("--method", default=None,
                     help="diseil, a baseline (safedagger, dropoutdagger, ensembledagger, "
                          "thriftydagger, stagger, diffdagger), a control (a2-random, "
                          "a3-greedy, a8-fallback, ...) or a knockout (default: the config's, "
                          "diseil as shipped)")
    run.add_argument("--budget", type=int, default=None,
                     help="the budget beyond D0, in the config's budget_unit (demonstrations as "
                          "shipped; default: the config's)")
    run.add_argument("--out", type=given_path, default=None, help="output folder (default bags/<run_id>)")
    run.add_argument("--in-process", action="store_true",
                     help="run the loop in this process (no ROS graph)")
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    run.add_argument("--attach", action="store_true",
                     help="use nodes already running on this ROS domain instead of starting them")
    run.add_argument("--namespace", type=ros_namespace, default=None, metavar="NS",
                     help="the station's ROS namespace, e.g. /station_a: its nodes, topics and "
                          "services move under it, so stations in different namespaces share "
                          "a ROS domain (default /; a resumed run keeps its own)")
    run.add_argument("--resume", type=given_path, default=None, metavar="DIR",
                     help="continue the interrupted or crashed run in DIR from its bags, with "
                          "its own config and seed, the way it was run (graph or in process)")

    replay = sub.add_parser("replay", help="rebuild a run's summary.json from its bags alone")
    replay.add_argument("run_dir", type=given_path)
    replay.add_argument("--out", type=given_path, default=None,
                        help="where to write the summary (default: print it)")

    bench = sub.add_parser("bench", help="run a grid of methods and seeds, then aggregate")
    csv = lambda cast: (lambda text: [cast(v) for v in text.split(",") if v])  # noqa: E731
    bench.add_argument("--task", type=csv(str), default=["gridworld"],
                       help="comma-separated tasks: gridworld, pusht, pusht_full, lift, door, wipe "
                            "(default gridworld)")
    bench.add_argument("--obs", type=csv(str), default=["state"],
                       help="comma-separated observations: state, image (default state)")
    bench.add_argument("--methods", default="all",
                       help="comma-separated method names, 'all' (every method for the task "
                            "that needs no model server) or 'models' (those that do)")
    bench.add_argument("--seeds", type=int, default=9,
                       help="seeds per cell: FIRST..FIRST+N-1 (default 9)")
    bench.add_argument("--first-seed", type=seed_number, default=0, metavar="FIRST",
                       help="the first seed (default 0; the study protocol develops on seeds "
                            "from 1000, results/README.md)")
    bench.add_argument("--budget", type=csv(int), default=[20],
                       help="comma-separated budgets, e.g. 10,20,40 (default 20)")
    bench.add_argument("--jobs", type=int, default=2,
                       help="runs at once, one process each (default 2)")
    bench.add_argument("--out", type=given_path, required=True,
                       help="the bench folder: runs/, results.json, tables, figures")
    bench.add_argument("--graph", action="store_true",
                       help="run every job through the ROS 2 node graph (one domain per "
                            "running job) instead of in process")
    bench.add_argument("--ray", metavar="ADDRESS", default=None,
                       help="run each job as a Ray task on the cluster at ADDRESS (host:port "
                            "of its head, or 'auto': the cluster this machine is in) instead "
                            "of on --jobs local processes; every node needs diseil_ros")
    bench.add_argument("--ray-cpus", type=float, default=None, metavar="N",
                       help="CPUs each Ray job holds (default 1, or 2 with --graph)")
    bench.add_argument("--ray-gpus", type=float, default=0.0, metavar="N",
                       help="GPUs each Ray job holds, e.g. 0.25 to share one GPU among four "
                            "jobs (default 0: the job sees no GPU)")
    bench.add_argument("--aggregate-only", action="store_true",
                       help="run nothing; aggregate the runs of the grid that have finished")
    bench.add_argument("--set", dest="settings", action="append", default=[], metavar="KEY=VALUE",
                       help="override one config value in every run, e.g. heldout_limit=50 "
                            "(repeatable; VALUE is read as YAML)")

    expert = sub.add_parser("expert-eval", help="success rate of the task's scripted expert")
    expert.add_argument("--task", required=True, help="lift, door, wipe, pusht or pusht_full")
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

    export = sub.add_parser("export", help="a finished run's demonstrations (D0 and each "
                                           "round's) as a robomimic HDF5 dataset")
    export.add_argument("run_dir", type=given_path)
    export.add_argument("--format", dest="fmt", default="robomimic", choices=["robomimic"],
                        help="the dataset layout (default robomimic)")
    export.add_argument("--out", type=given_path, required=True,
                        help="the folder the dataset goes into (created under an existing "
                             "parent); the file is RUN_ID.hdf5")
    export.add_argument("--no-images", action="store_true",
                        help="a state run: leave out the pictures rendered from its states")

    render = sub.add_parser("render", help="animate a recorded failure or demonstration "
                                           "(GIF or MP4) from its round's bag alone")
    render.add_argument("run_dir", type=given_path)
    render.add_argument("--round", dest="round_index", type=int, required=True,
                        help="the round whose bag holds the episode (0: D0)")
    render.add_argument("--episode", type=int, default=None,
                        help="the failure's episode id; with --demonstration, which of the "
                             "round's demonstrations (default 0)")
    render.add_argument("--demonstration", action="store_true",
                        help="render the round's demonstration instead of a failure")
    render.add_argument("--out", type=given_path, default=None,
                        help="a .gif or .mp4 (default RUN_DIR/render/round_NNN_....gif)")
    render.add_argument("--fps", type=float, default=10.0, help="frames per second (default 10)")
    render.add_argument("--stride", type=int, default=1,
                        help="render every N-th step (t* and the last step always; default 1)")

    report = sub.add_parser("report", help="one self-contained HTML report of a run (from its "
                                           "bags alone) or of a bench (its results beside the "
                                           "paper's)")
    report.add_argument("folder", type=given_path, help="a run folder (round_NNN bags) or a bench "
                                                  "folder (results.json)")
    report.add_argument("--out", type=given_path, default=None,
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
    sweep.add_argument("--out", type=given_path, default=None, help="also write the sweep as JSON")

    serve = sub.add_parser("serve-model", help="serve the bundled SmolLM2-135M (or a GGUF) on "
                                               "127.0.0.1 for the reasoning stack, until Ctrl-C")
    serve.add_argument("gguf", nargs="?", type=given_path, default=None,
                       help="a GGUF model file (default: the SmolLM2-135M the setup installs)")
    serve.add_argument("--port", type=int, default=8000, help="port on 127.0.0.1 (default 8000)")
    serve.add_argument("--threads", type=int, default=1,
                       help="CPU threads (default 1: ggml's threads spin while they wait for "
                            "each other, so give it more only where cores are left over "
                            "beside the run)")
    serve.add_argument("--context", type=int, default=8192, help="context tokens (default 8192)")

    profile = sub.add_parser("dds-profile", help="the Fast DDS profile for this host of a node "
                                                 "graph split across hosts (README, Across hosts)")
    profile.add_argument("--host", required=True, help="this host's IPv4 address")
    profile.add_argument("--hosts", type=csv(str), required=True,
                         help="comma-separated IPv4 addresses of every host of the graph")
    profile.add_argument("--out", type=given_path, default=None, help="write it here (default: print)")
    return parser


