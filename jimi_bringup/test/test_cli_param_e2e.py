"""`jimi param list/get/set` and `jimi node list/info` against a live node of this process."""

import pytest
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node

from jimi_bringup.cli import main
from jimi_bringup.cli.graph import CliNode


@pytest.mark.e2e
def test_param_list_get_set_and_refusals(
    ros_domain_id: int, capsys: pytest.CaptureFixture[str]
) -> None:
    cli = CliNode('param_host')
    target = Node('param_target', context=cli.context)
    target.declare_parameter('gain', 2.5, ParameterDescriptor(description='a gain [N m/rad]'))
    target.declare_parameter('mode', 'hold', ParameterDescriptor(read_only=True))
    cli.executor.add_node(target)
    try:
        assert main.main(['param', 'list', '/param_target', '--timeout', '30']) == 0
        names = capsys.readouterr().out.split()
        assert {'gain', 'mode', 'use_sim_time'} <= set(names)
        assert main.main(['param', 'get', 'param_target', 'gain']) == 0
        assert capsys.readouterr().out == 'Double value is: 2.5\n'
        assert main.main(['param', 'set', 'param_target', 'gain', '7.25']) == 0
        assert 'Set parameter successful' in capsys.readouterr().out
        assert target.get_parameter('gain').value == 7.25
        assert main.main(['param', 'set', 'param_target', 'mode', 'hop']) == 1
        assert 'setting mode failed: ' in capsys.readouterr().err
        assert target.get_parameter('mode').value == 'hold'
        assert main.main(['param', 'get', 'param_target', 'nope']) == 1
        assert "has no parameter 'nope'" in capsys.readouterr().err
        assert main.main(['param', 'get', '/nobody', 'x', '--timeout', '0.5']) == 1
        assert "no parameter service '/nobody/get_parameters'" in capsys.readouterr().err

        assert main.main(['node', 'list']) == 0
        assert '/param_target' in capsys.readouterr().out.split()
        assert main.main(['node', 'info', 'param_target']) == 0
        info = capsys.readouterr().out.splitlines()
        assert info[0] == '/param_target'
        assert '    /param_target/set_parameters: rcl_interfaces/srv/SetParameters' in info
        assert main.main(['node', 'info', '/param_targt', '--timeout', '3']) == 1
        assert 'did you mean: /param_target' in capsys.readouterr().err
    finally:
        cli.close()
        target.destroy_node()
