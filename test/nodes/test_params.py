"""A node's run parameters describe themselves the way `ros2 param describe` shows them
(through rclpy's describe_parameters service), and refuse changes while the run runs."""
import json
import subprocess
import sys

from diseil_ros.config import RunConfig, flatten
from diseil_ros.nodes.params import OPTIONAL_INTEGERS

from .conftest import ros_env

PROBE = r'''
import json, rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rcl_interfaces.srv import DescribeParameters, ListParameters, SetParameters
from diseil_ros.nodes.params import declare_run_config

rclpy.init()
node = Node("probe")
declare_run_config(node)
asker = Node("asker")
executor = SingleThreadedExecutor()
executor.add_node(node)
executor.add_node(asker)

def call(srv, name, request):
    client = asker.create_client(srv, name)
    assert client.wait_for_service(timeout_sec=20), name
    future = client.call_async(request)
    executor.spin_until_future_complete(future, timeout_sec=20)
    return future.result()

names = call(ListParameters, "/probe/list_parameters", ListParameters.Request()).result.names
described = call(DescribeParameters, "/probe/describe_parameters",
                 DescribeParameters.Request(names=list(names))).descriptors
refused = call(SetParameters, "/probe/set_parameters", SetParameters.Request(
    parameters=[Parameter("budget", value=3).to_parameter_msg()])).results[0]
print(json.dumps({"descriptors": {d.name: {
    "description": d.description, "read_only": d.read_only,
    "choices": d.additional_constraints,
    "range": bool(d.integer_range or d.floating_point_range)} for d in described},
    "refused": {"successful": refused.successful, "reason": refused.reason},
    "budget": node.get_parameter("budget").value}))
rclpy.shutdown()
'''


def test_every_run_parameter_describes_itself_and_refuses_changes(domain):
    result = subprocess.run([sys.executable, "-c", PROBE], env=ros_env(domain),
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr[-3000:]
    out = json.loads(result.stdout.strip().splitlines()[-1])
    descriptors = out["descriptors"]
    run_names = list(flatten(RunConfig().model_dump())) + list(OPTIONAL_INTEGERS)
    for name in run_names:
        d = descriptors[name]
        assert d["description"] and d["description"] != name, name
        assert d["read_only"], name
    assert descriptors["obs"]["choices"] == "one of: state, image"
    assert descriptors["budget_unit"]["choices"] == ("one of: demonstrations, expert_steps, "
                                                     "teacher_seconds")
    assert descriptors["flag.eta_quantile"]["range"] and descriptors["budget"]["range"]
    assert not out["refused"]["successful"] and "read-only" in out["refused"]["reason"]
    assert out["budget"] == RunConfig().budget
