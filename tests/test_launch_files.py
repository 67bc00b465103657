"""Launch files and graph configurations (launch_ros is not installable here, so they are checked
statically: every node they start is a declared executable, every parameter they set is one the
node declares, every file they name exists)."""

import ast
import importlib
import importlib.metadata
import pathlib

import pytest
import yaml

ROOT = pathlib.Path(__file__).resolve().parents[1]
LAUNCH = sorted((ROOT / "src/lambda_experiments/launch").glob("*.launch.py"))
GRAPHS = ROOT / "src/lambda_experiments/config/graphs"


def _nodes(path):
    """(package, executable, name) of every launch_ros Node(...) in a launch file."""
    tree = ast.parse(path.read_text())
    out = []
    for call in ast.walk(tree):
        if isinstance(call, ast.Call) and getattr(call.func, "id", None) == "Node":
            kw = {k.arg: k.value.value for k in call.keywords if isinstance(k.value, ast.Constant)}
            out.append((kw["package"], kw["executable"], kw["name"]))
    return out


def _entry_point(pkg, exe):
    eps = importlib.metadata.distribution(pkg).entry_points
    return next(e.value for e in eps if e.group == "console_scripts" and e.name == exe)


@pytest.mark.parametrize("path", LAUNCH, ids=[p.name for p in LAUNCH])
def test_launch_file_starts_declared_executables(path):
    compile(path.read_text(), str(path), "exec")
    nodes = _nodes(path)
    assert len(nodes) >= 5
    for pkg, exe, _ in nodes:
        assert _entry_point(pkg, exe).endswith("_node:main"), (pkg, exe)
    graph = GRAPHS / path.name.replace(".launch.py", ".yaml")
    sections = yaml.safe_load(graph.read_text())
    assert set(sections) <= {name for _, _, name in nodes}, "graph YAML names a node the launch file lacks"


def test_graph_parameters_are_declared_by_their_nodes(ros):
    """Every parameter a graph YAML sets is declared by the node it addresses."""
    from rclpy.node import Node

    by_name = {name: (pkg, exe) for path in LAUNCH for pkg, exe, name in _nodes(path)}
    for graph in sorted(GRAPHS.glob("*.yaml")):
        for node_name, section in yaml.safe_load(graph.read_text()).items():
            pkg, exe = by_name[node_name]
            module = importlib.import_module(_entry_point(pkg, exe).split(":")[0])
            cls = next(
                getattr(module, n) for n in dir(module)
                if isinstance(getattr(module, n), type) and issubclass(getattr(module, n), Node)
                and getattr(module, n).__module__ == module.__name__
            )
            node = ros.add(cls(context=ros.context))
            missing = [p for p in section["ros__parameters"] if not node.has_parameter(p)]
            assert missing == [], f"{graph.name}: {node_name} does not declare {missing}"


def test_launch_defaults_name_shipped_files():
    for path in LAUNCH:
        text = path.read_text()
        if "exp1_steps.yaml" in text:
            assert (ROOT / "src/waterbrake_bridge/config/exp1_steps.yaml").is_file()
        if "mu_controller_1600rpm.yaml" in text:
            assert (ROOT / "src/lambda_mu_controller/config/mu_controller_1600rpm.yaml").is_file()
