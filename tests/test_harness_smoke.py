"""The harness itself, with real processes: a talker in its own process, a subscriber here."""

import os
import sys
from pathlib import Path

import pytest
from std_msgs.msg import String

import ros_harness
from ros_harness import ProcessGroup, resolve_executable, wait_for

TALKER = Path(__file__).resolve().with_name('_talker.py')
_started = {}


def test_environment_is_isolated(ros_domain_id):
    assert 1 <= ros_domain_id <= 100
    assert os.environ['ROS_DOMAIN_ID'] == str(ros_domain_id)
    assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'


def test_talker_reaches_test_process(start_process, ros_node):
    received = ros_node.subscribe(String, 'harness_chatter')
    talker = start_process([sys.executable, str(TALKER), '--topic', 'harness_chatter',
                            '--prefix', 'smoke'], name='talker')
    wait_for(lambda: received, timeout=20, message='a String from the talker process')
    assert received[0].data.startswith('smoke ')
    assert talker.is_running()
    assert talker.log_path.is_file()
    _started['talker'] = talker


def test_talker_gone_after_teardown():
    talker = _started.get('talker')
    assert talker is not None, 'runs after test_talker_reaches_test_process'
    assert not talker.is_running()
    assert talker.returncode == 0, talker.read_log()   # stopped by SIGINT, cleanly
    assert not talker.killed
    with pytest.raises(ProcessLookupError):
        os.kill(talker.pid, 0)
    log = talker.read_log()
    assert 'talker ready' in log and 'talker: shutting down' in log


def test_start_node_passes_ros_args(start_node, ros_node, monkeypatch):
    # start_node as for an installed executable; the talker stands in for one.
    monkeypatch.setattr(ros_harness, 'resolve_executable', lambda pkg, exe: TALKER)
    received = ros_node.subscribe(String, 'remapped_chatter')
    node = start_node('arm_model', 'talker', '--prefix', 'remapped',
                      ros_args=['-r', 'chatter:=remapped_chatter'])
    assert node.cmd[-3:] == ['--ros-args', '-r', 'chatter:=remapped_chatter']
    node.wait_for_output('talker ready on /remapped_chatter', timeout=15)
    wait_for(lambda: received, timeout=20, message='a String on the remapped topic')
    assert received[0].data.startswith('remapped ')


def test_service_call_with_arm_interfaces(start_process, ros_node):
    from arm_interfaces.srv import ListModels
    start_process([sys.executable, str(TALKER), '--prefix', 'served',
                   '--service', 'harness_list_models'], name='server')
    response = ros_node.call(ListModels, 'harness_list_models', timeout=20)
    assert list(response.names) == ['served']


def test_resolve_executable_like_ros2_run():
    from ament_index_python.packages import get_package_prefix
    prefix = Path(get_package_prefix('arm_model'))
    assert prefix.name == 'arm_model' and prefix.parent.name == 'install'
    exe = resolve_executable('arm_model', 'model_server')
    assert exe == prefix / 'lib' / 'arm_model' / 'model_server'
    with pytest.raises(FileNotFoundError):
        resolve_executable('arm_model', 'no_such_executable')
    with pytest.raises(FileNotFoundError):
        resolve_executable('no_such_package_xyz', 'x')


def test_stubborn_process_is_killed(tmp_path):
    group = ProcessGroup(tmp_path)
    code = ('import signal, time\n'
            'signal.signal(signal.SIGINT, signal.SIG_IGN)\n'
            'signal.signal(signal.SIGTERM, signal.SIG_IGN)\n'
            'print("stubborn ready", flush=True)\n'
            'time.sleep(60)\n')
    proc = group.start_process([sys.executable, '-c', code], name='stubborn')
    proc.wait_for_output('stubborn ready', timeout=15)
    assert proc.stop(sigint_timeout=0.3, sigterm_timeout=0.3) == -9
    assert proc.killed and not proc.is_running()
    assert 'SIGTERM/SIGKILL' in proc.read_log()
