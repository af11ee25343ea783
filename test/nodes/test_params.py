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
from diseil_ros.nodes import params

rclpy.init()
node = Node("probe")
params.declare_run_config(node)
asker = Node("asker")
executor = SingleThreadedExecutor()
executor.add_node(node)
executor.add_node(asker)
own = {}  # each node's own parameters, on a node of its own
for table in ("COORDINATOR", "SIM_BRIDGE", "CLIENT", "SCRIPTED_TEACHER"):
    own[table] = Node(f"probe_{table.lower()}")
    params.declare_node_parameters(own[table], getattr(params, f"{table}_PARAMETERS"))
    executor.add_node(own[table])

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
def described_as(descriptors):
    return {d.name: {"description": d.description, "read_only": d.read_only,
                     "choices": d.additional_constraints,
                     "range": bool(d.integer_range or d.floating_point_range)}
            for d in descriptors}

node_level = {}
for table, n in own.items():
    listed = call(ListParameters, f"/{n.get_name()}/list_parameters",
                  ListParameters.Request()).result.names
    node_level[table] = described_as(call(DescribeParameters, f"/{n.get_name()}/describe_parameters",
                                          DescribeParameters.Request(names=list(listed))).descriptors)
print(json.dumps({"descriptors": described_as(described), "node_level": node_level,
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
    assert descriptors["partition.fixed_k"]["range"]  # unset, and still bounded 2..100
    assert not out["refused"]["successful"] and "read-only" in out["refused"]["reason"]
    assert out["budget"] == RunConfig().budget
    from diseil_ros.nodes import params

    for table, described in out["node_level"].items():
        spec = getattr(params, f"{table}_PARAMETERS")
        for name, parameter in spec.items():
            d = described[name]
            assert d["description"] and d["description"] != name and d["read_only"], (table, name)
            numeric = isinstance(parameter.default, (int, float)) and not isinstance(parameter.default, bool)
            assert d["range"] == numeric, (table, name)


PARAMS_FILE_PROBE = r'''
import json, sys, rclpy
from rclpy.node import Node
from diseil_ros.nodes import params

rclpy.init(args=sys.argv)
node = Node("probe")
print(json.dumps(params.declare_run_config(node).model_dump()))
rclpy.shutdown()
'''


def test_every_shipped_config_is_a_params_file_every_node_takes(domain):
    """`--ros-args --params-file config/<task>.yaml` (the README's across-hosts recipe): the
    probe declares every run parameter, the union of what each node declares from its
    prefixes, so a file every node takes is one the probe takes; it must read back what
    `diseil run` reads from the same file (a real value written 10 is a double's 10.0)."""
    from diseil_ros.config import load_config
    from diseil_ros.paths import config_dir

    for path in sorted(config_dir().glob("*.yaml")):
        result = subprocess.run([sys.executable, "-c", PARAMS_FILE_PROBE, "--ros-args",
                                 "--params-file", str(path)], env=ros_env(domain),
                                capture_output=True, text=True, timeout=120)
        assert result.returncode == 0, (path.name, result.stderr[-2000:])
        declared = json.loads(result.stdout.strip().splitlines()[-1])
        assert flatten(declared) == flatten(load_config(path).model_dump()), path.name
