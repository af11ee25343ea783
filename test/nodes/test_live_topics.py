"""A round is published live as it happens (issue 20): a subscriber on the domain sees the
prescriptions, evaluations and round reports of a run while it runs, every message has its
header stamp, and the bag logs each at that stamp, in the order the round made them."""
import glob
import json
import subprocess
import sys
import time

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from diseil_ros.nodes.lifecycle import spinning_node

from .conftest import our_node_processes, ros_env

ORDER = ["/diseil/failures", "/diseil/mode_set", "/diseil/prescription", "/diseil/demonstration",
         "/diseil/evaluation", "/diseil/round_report", "/diseil/checkpoint"]


def test_a_run_is_published_live_and_its_bags_keep_the_event_times(tmp_path, domain):
    from diseil_ros.msg import Evaluation, Prescription, RoundReport

    out = tmp_path / "live"
    seen: dict[str, list] = {"prescription": [], "evaluation": [], "report": []}
    with spinning_node("viewer", domain_id=domain) as node:
        node.create_subscription(Prescription, "/diseil/prescription",
                                 lambda m: seen["prescription"].append(m.round_index), 10)
        node.create_subscription(Evaluation, "/diseil/evaluation",
                                 lambda m: seen["evaluation"].append(m.round_index), 10)
        node.create_subscription(RoundReport, "/diseil/round_report",
                                 lambda m: seen["report"].append(m.round_index), 10)
        proc = subprocess.run([sys.executable, "-m", "diseil_ros.cli", "run", "--budget", "3",
                               "--seed", "0", "--out", str(out)], env=ros_env(domain),
                              capture_output=True, text=True, timeout=300)
        time.sleep(0.5)
    assert proc.returncode == 0, proc.stderr
    assert seen["prescription"] == [1, 2, 3]
    assert seen["evaluation"][-3:] == [1, 2, 3] and seen["report"][-3:] == [1, 2, 3]
    for r in (1, 2, 3):
        order = []
        (path,) = glob.glob(str(out / f"round_{r:03d}" / "*.mcap"))
        with open(path, "rb") as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            for _, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
                stamp = decoded.header.stamp.sec * 10**9 + decoded.header.stamp.nanosec
                assert stamp > 0 and message.log_time == stamp, channel.topic
                if channel.topic != "/diseil/run_info" and (not order or order[-1] != channel.topic):
                    order.append(channel.topic)
        assert order == ORDER, order
    summary = json.loads((out / "summary.json").read_text())
    assert summary["demonstrations_used"] == 3
    assert not our_node_processes(domain)
