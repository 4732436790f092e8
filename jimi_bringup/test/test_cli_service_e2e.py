"""`jimi service list/call` against a live service server in this process."""

from pathlib import Path
from typing import Any

import pytest
from std_srvs.srv import SetBool
import yaml

from jimi_bringup.cli import main
from jimi_bringup.cli.graph import CliNode
from jimi_bringup.cli.testing import run_jimi


@pytest.mark.e2e
def test_call_arms_a_server_and_prints_the_response(
    ros_env: dict[str, str], tmp_path: Path
) -> None:
    requests: list[bool] = []

    def arm(request: Any, response: Any) -> Any:
        requests.append(request.data)
        response.success = True
        response.message = f'armed={request.data}'
        return response

    cli = CliNode('service_server')
    cli.node.create_service(SetBool, '/test_driver/arm', arm)
    try:
        result = run_jimi(
            [
                'service',
                'call',
                'test_driver/arm',
                'std_srvs/SetBool',
                '{data: true}',
                '--timeout',
                '60',
            ],
            ros_env,
            timeout=90.0,
        )
        listing = run_jimi(['service', 'list', '-t', '--spin-time', '3'], ros_env)
    finally:
        cli.close()
    assert result.returncode == 0, result.stdout + result.stderr
    assert requests == [True]
    response = yaml.safe_load(result.stdout.split('response:')[1])
    assert response == {'success': True, 'message': 'armed=True'}
    assert '/test_driver/arm [std_srvs/srv/SetBool]' in listing.stdout.splitlines()


@pytest.mark.e2e
def test_service_call_errors(ros_domain_id: int, capsys: pytest.CaptureFixture[str]) -> None:
    assert (
        main.main(['service', 'call', '/nobody/arm', 'std_srvs/SetBool', '{}', '--timeout', '0.5'])
        == 1
    )
    assert "service '/nobody/arm' is not available after 0.5 s" in capsys.readouterr().err
    assert main.main(['service', 'call', '/x', 'std_srvs/SetBol', '{}']) == 1
    assert 'did you mean std_srvs/srv/SetBool?' in capsys.readouterr().err
    assert main.main(['service', 'call', '/x', 'std_srvs/SetBool', '{dat: 1}']) == 1
    assert "unknown field 'dat' of std_srvs/srv/SetBool_Request" in capsys.readouterr().err
