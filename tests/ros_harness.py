"""Integration-test harness for ROS 2 processes (pytest plugin).

Loaded by ``tests/conftest.py`` and, for every test directory, by ``run_tests.sh``
(``-p ros_harness`` with ``tests/`` on ``PYTHONPATH``). Importing this module sets, in
``os.environ`` and before any test imports rclpy:

* ``ROS_DOMAIN_ID``: one per test session, 1..100 from the pid (``ARM_TEST_ROS_DOMAIN_ID``
  overrides it);
* ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``.

Fixtures
--------
``start_node(package, executable, *args, ros_args=None, env=None, name=None)``
    Starts ``<get_package_prefix(package)>/lib/<package>/<executable>`` (the file
    ``ros2 run`` runs) as its own process; output goes to a log file under ``tmp_path``.
``start_process(cmd, env=None, name=None)``
    The same for any command line (e.g. ``[sys.executable, 'tests/_talker.py']``).
``ros_node``
    A :class:`RosTestNode`: its own rclpy context, a node and an executor spinning in a
    background thread; with helpers ``subscribe``, ``publisher``, ``call``.
``ros_domain_id``
    The session's ROS_DOMAIN_ID.

Processes are always stopped at teardown: SIGINT, wait, then SIGTERM, then SIGKILL
(to the whole process group). When a test fails, the logs of the processes it started
are attached to its report.

Helpers: :func:`wait_for`, :func:`resolve_executable`, :class:`ManagedProcess`,
:class:`ProcessGroup` (the same without fixtures).
"""

from __future__ import annotations

import atexit
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Optional, Sequence

import pytest

__all__ = [
    'ManagedProcess',
    'ProcessGroup',
    'RosTestNode',
    'WaitTimeout',
    'ros_domain_id',
    'ros_node',
    'resolve_executable',
    'session_domain_id',
    'start_node',
    'start_process',
    'wait_for',
]


# ---------------------------------------------------------------------------
# Environment: before rclpy is imported anywhere in the test process.

def session_domain_id(pid: Optional[int] = None) -> int:
    """ROS_DOMAIN_ID for this test session: ARM_TEST_ROS_DOMAIN_ID, else 1..100 from the pid.

    1..100 keeps Fast DDS's ports (7400 + 250 * id + ...) below Linux's ephemeral range;
    0, the default domain, is avoided so tests never meet nodes run by hand.
    """
    forced = os.environ.get('ARM_TEST_ROS_DOMAIN_ID')
    if forced:
        value = int(forced)
        if not 0 <= value <= 232:
            raise ValueError('ARM_TEST_ROS_DOMAIN_ID must be in 0..232, got %r' % forced)
        return value
    return (os.getpid() if pid is None else pid) % 100 + 1


def _setup_environment() -> int:
    domain = session_domain_id()
    os.environ['ROS_DOMAIN_ID'] = str(domain)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.pop('ROS_STATIC_PEERS', None)
    os.environ.pop('ROS_LOCALHOST_ONLY', None)  # deprecated in Jazzy; the RANGE rules
    return domain


# At import, i.e. when pytest loads the plugin/conftest, before test modules import rclpy
# (rclpy reads these when a context is initialised).
_DOMAIN_ID = _setup_environment()


# ---------------------------------------------------------------------------
# Waiting

class WaitTimeout(AssertionError):
    """wait_for gave up."""


def wait_for(condition: Callable[[], Any], timeout: float = 10.0, interval: float = 0.05,
             message: Optional[str] = None) -> Any:
    """Poll ``condition()`` until it returns something truthy; return that value.

    Raises :class:`WaitTimeout` (an AssertionError, so a test fails with ``message``)
    after ``timeout`` seconds. Exceptions from ``condition`` propagate.
    """
    deadline = time.monotonic() + timeout
    while True:
        value = condition()
        if value:
            return value
        if time.monotonic() >= deadline:
            what = message or getattr(condition, '__name__', 'condition')
            raise WaitTimeout('timed out after %.1f s waiting for %s' % (timeout, what))
        time.sleep(interval)


# ---------------------------------------------------------------------------
# Processes

def resolve_executable(package: str, executable: str) -> Path:
    """The file ``ros2 run package executable`` runs: ``<prefix>/lib/<package>/<executable>``.

    The prefix comes from the ament index (``ament_index_python.get_package_prefix``),
    i.e. from AMENT_PREFIX_PATH as set by ``source env.sh``.
    """
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix
    try:
        prefix = get_package_prefix(package)
    except PackageNotFoundError as exc:
        raise FileNotFoundError('package %r not found in the ament index (AMENT_PREFIX_PATH=%s); '
                                'run `bash setup.sh` and `source env.sh`'
                                % (package, os.environ.get('AMENT_PREFIX_PATH', ''))) from exc
    path = Path(prefix) / 'lib' / package / executable
    if not path.is_file():
        have = sorted(p.name for p in path.parent.iterdir()) if path.parent.is_dir() else []
        raise FileNotFoundError('no executable %r in %s (found: %s)'
                                % (executable, path.parent, ', '.join(have) or 'nothing'))
    if not os.access(path, os.X_OK):
        raise PermissionError('%s is not executable' % path)
    return path


class ManagedProcess:
    """A child process whose stdout+stderr go to ``log_path``; stop() always ends it."""

    def __init__(self, cmd: Sequence[str], log_path: Path, env: Optional[Mapping[str, str]] = None,
                 name: Optional[str] = None, cwd: Optional[os.PathLike] = None):
        self.cmd = [str(c) for c in cmd]
        self.name = name or Path(self.cmd[0]).name
        self.log_path = Path(log_path)
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        full_env = dict(os.environ)
        full_env.update({'PYTHONUNBUFFERED': '1', 'RCUTILS_COLORIZED_OUTPUT': '0',
                         'RCUTILS_LOGGING_BUFFERED_STREAM': '0'})
        if env:
            full_env.update({k: str(v) for k, v in env.items()})
        self.env = full_env
        self.killed = False          # needed SIGTERM/SIGKILL
        self.stop_signal = None      # last signal sent by stop()
        self._log = open(self.log_path, 'wb')
        header = ('$ %s\n' % ' '.join(self.cmd)).encode()
        self._header_len = len(header)  # the process's own output starts after this line
        self._log.write(header)
        self._log.flush()
        self.started = time.monotonic()
        self.proc = subprocess.Popen(self.cmd, stdin=subprocess.DEVNULL, stdout=self._log,
                                     stderr=subprocess.STDOUT, env=full_env, cwd=cwd,
                                     start_new_session=True)
        _LIVE.add(self)

    @property
    def pid(self) -> int:
        return self.proc.pid

    @property
    def returncode(self) -> Optional[int]:
        return self.proc.poll()

    def is_running(self) -> bool:
        return self.proc.poll() is None

    def read_log(self) -> str:
        try:
            return self.log_path.read_text(errors='replace')
        except FileNotFoundError:
            return ''

    def read_output(self) -> str:
        """What the process printed so far (the log without the harness's own lines)."""
        try:
            with open(self.log_path, 'rb') as fh:
                fh.seek(self._header_len)
                data = fh.read()
        except FileNotFoundError:
            return ''
        text = data.decode(errors='replace')
        cut = text.find('\n[ros_harness] ')
        return text if cut < 0 else text[:cut + 1]

    def wait_for_output(self, text: str, timeout: float = 15.0) -> str:
        """Wait until the process prints ``text``; fail early if it exits. Returns the output."""
        def seen():
            running = self.is_running()  # before reading: output then is complete if it exited
            out = self.read_output()
            if text in out:
                return out
            if not running:
                raise AssertionError('%s exited (code %s) before printing %r; log:\n%s'
                                     % (self.name, self.proc.returncode, text, self.read_log()))
            return None
        return wait_for(seen, timeout, message='%r in the output of %s' % (text, self.name))

    def _signal(self, sig: int) -> None:
        self.stop_signal = sig
        try:
            os.killpg(self.proc.pid, sig)  # the whole session: the node and its children
        except ProcessLookupError:
            pass
        except PermissionError:
            self.proc.send_signal(sig)

    def stop(self, sigint_timeout: float = 5.0, sigterm_timeout: float = 3.0) -> int:
        """SIGINT, wait; SIGTERM, wait; SIGKILL. Returns the exit code (negative: signal)."""
        try:
            if self.proc.poll() is None:
                self._signal(signal.SIGINT)
                try:
                    self.proc.wait(sigint_timeout)
                except subprocess.TimeoutExpired:
                    self.killed = True
                    self._signal(signal.SIGTERM)
                    try:
                        self.proc.wait(sigterm_timeout)
                    except subprocess.TimeoutExpired:
                        self._signal(signal.SIGKILL)
                        self.proc.wait()
            else:
                # Exited by itself; still end anything it left in its process group.
                try:
                    os.killpg(self.proc.pid, signal.SIGKILL)
                except (ProcessLookupError, PermissionError):
                    pass
        finally:
            if not self._log.closed:
                if self.killed:
                    self._log.write(b'\n[ros_harness] did not stop on SIGINT within %.1f s: '
                                    b'sent SIGTERM/SIGKILL\n' % sigint_timeout)
                self._log.write(b'[ros_harness] exit code %d after %.1f s\n'
                                % (self.proc.returncode, time.monotonic() - self.started))
                self._log.close()
            _LIVE.discard(self)
        return self.proc.returncode

    def __enter__(self) -> 'ManagedProcess':
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def __repr__(self) -> str:
        return '<ManagedProcess %s pid=%d rc=%s>' % (self.name, self.pid, self.proc.poll())


_LIVE: 'set[ManagedProcess]' = set()


@atexit.register
def _stop_leftovers() -> None:  # e.g. after an interrupted session
    for p in list(_LIVE):
        try:
            p.stop(sigint_timeout=2.0, sigterm_timeout=1.0)
        except Exception:
            pass


class ProcessGroup:
    """Starts processes with logs in ``log_dir`` and stops them all (newest first)."""

    def __init__(self, log_dir: os.PathLike):
        self.log_dir = Path(log_dir)
        self.processes: 'list[ManagedProcess]' = []

    def _log_path(self, name: str) -> Path:
        n = sum(1 for p in self.processes if p.name == name)
        return self.log_dir / ('%s.log' % name if n == 0 else '%s.%d.log' % (name, n))

    def start_process(self, cmd: Sequence[str], env: Optional[Mapping[str, str]] = None,
                      name: Optional[str] = None, cwd: Optional[os.PathLike] = None) -> ManagedProcess:
        name = name or Path(str(cmd[0])).name
        proc = ManagedProcess(cmd, self._log_path(name), env=env, name=name, cwd=cwd)
        self.processes.append(proc)
        return proc

    def start_node(self, package: str, executable: str, *args: str,
                   ros_args: Optional[Iterable[str]] = None,
                   env: Optional[Mapping[str, str]] = None,
                   name: Optional[str] = None) -> ManagedProcess:
        """Like ``ros2 run package executable args... [--ros-args ros_args...]``."""
        cmd = [str(resolve_executable(package, executable)), *map(str, args)]
        ros_args = list(ros_args or [])
        if ros_args:
            cmd += ['--ros-args', *map(str, ros_args)]
        return self.start_process(cmd, env=env, name=name or executable)

    def stop_all(self) -> None:
        errors = []
        for proc in reversed(self.processes):
            try:
                proc.stop()
            except Exception as exc:  # keep stopping the others
                errors.append(exc)
        if errors:
            raise errors[0]

    def logs(self) -> 'list[tuple[str, str]]':
        return [(p.name, p.read_log()) for p in self.processes]


# ---------------------------------------------------------------------------
# rclpy in the test process

class RosTestNode:
    """An rclpy node in its own context, spun by an executor in a background thread."""

    def __init__(self, name: str = 'arm_test_node'):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        self.context = rclpy.Context()
        # No rclpy signal handlers: Ctrl-C and pytest-timeout stay pytest's.
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.subscriptions: list = []
        self._stop = threading.Event()
        self._error: Optional[BaseException] = None
        self._thread = threading.Thread(target=self._spin, name='ros_node-spin', daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        try:
            while not self._stop.is_set() and self.context.ok():
                self.executor.spin_once(timeout_sec=0.05)
        except BaseException as exc:  # surfaced by check()/shutdown()
            if not self._stop.is_set():
                self._error = exc

    def check(self) -> None:
        """Re-raise an exception raised by a callback in the spin thread."""
        if self._error is not None:
            raise self._error

    # -- helpers -----------------------------------------------------------
    def subscribe(self, msg_type, topic: str, qos=10) -> list:
        """Subscribe; returns the list into which received messages are appended."""
        received: list = []
        self.subscriptions.append(
            self.node.create_subscription(msg_type, topic, received.append, qos))
        return received

    def publisher(self, msg_type, topic: str, qos=10):
        return self.node.create_publisher(msg_type, topic, qos)

    def in_spin_thread(self, fn: Callable[[], Any], timeout: float = 10.0):
        """``fn()`` run by the executor, in the spin thread; its return value.

        For rclpy's ActionClient: ``send_goal_async``, ``get_result_async`` and
        ``cancel_goal_async`` send the request and only then record its future, without a
        lock; called from another thread, the response can be taken by the spin thread in
        between and is dropped ("Ignoring unexpected goal response"), the future never
        completes. Sent from the spin thread, the response is taken after it."""
        task = self.executor.create_task(fn)
        self.executor.wake()
        wait_for(lambda: task.done() or self._error is not None, timeout,
                 interval=0.002, message='a task in the spin thread')
        self.check()
        return task.result()

    def wait_for_future(self, future, timeout: float = 10.0):
        """Wait until an rclpy future is done; return its result."""
        wait_for(lambda: future.done() or self._error is not None, timeout,
                 interval=0.01, message='a future to complete')
        self.check()
        return future.result()

    def call(self, srv_type, service: str, request=None, timeout: float = 10.0):
        """Call a service (waiting up to ``timeout`` for it to appear); return the response."""
        client = self.node.create_client(srv_type, service)
        try:
            deadline = time.monotonic() + timeout
            if not client.wait_for_service(timeout_sec=timeout):
                raise WaitTimeout('service %s not available after %.1f s' % (service, timeout))
            future = client.call_async(request if request is not None else srv_type.Request())
            return self.wait_for_future(future, max(0.1, deadline - time.monotonic()))
        finally:
            self.node.destroy_client(client)

    def shutdown(self) -> None:
        self._stop.set()
        self._thread.join(5.0)
        try:
            self.executor.shutdown(timeout_sec=1.0)
        finally:
            self.node.destroy_node()
            import rclpy
            rclpy.try_shutdown(context=self.context)
        self.check()


# ---------------------------------------------------------------------------
# pytest fixtures and hooks

@pytest.fixture(scope='session')
def ros_domain_id() -> int:
    """The ROS_DOMAIN_ID of this test session (already in os.environ)."""
    assert os.environ.get('ROS_DOMAIN_ID') == str(_DOMAIN_ID), \
        'ROS_DOMAIN_ID changed during the session'
    return _DOMAIN_ID


def _group(request, tmp_path) -> ProcessGroup:
    group = getattr(request.node, '_ros_harness_group', None)
    if group is None:
        group = ProcessGroup(tmp_path / 'ros_logs')
        request.node._ros_harness_group = group
        request.addfinalizer(lambda: _finish_group(request.node, group))
    return group


def _finish_group(item, group: ProcessGroup) -> None:
    group.stop_all()
    for p in group.processes:
        if p.killed:  # shown by pytest with the test's captured output (-rA, or on error)
            sys.stderr.write('ros_harness: %s did not stop on SIGINT; log %s:\n%s\n'
                             % (p.name, p.log_path, p.read_log()))


@pytest.fixture
def start_node(request, tmp_path, ros_domain_id):
    """``start_node(package, executable, *args, ros_args=None, env=None, name=None)``."""
    return _group(request, tmp_path).start_node


@pytest.fixture
def start_process(request, tmp_path, ros_domain_id):
    """``start_process(cmd, env=None, name=None, cwd=None)`` for any command line."""
    return _group(request, tmp_path).start_process


@pytest.fixture
def ros_node(request, ros_domain_id):
    """A :class:`RosTestNode` (own context, background executor), shut down at teardown."""
    helper = RosTestNode(name='arm_test_' + ''.join(
        c if c.isalnum() else '_' for c in request.node.name)[:60])
    yield helper
    helper.shutdown()


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    if report.when == 'call' and report.failed:
        group = getattr(item, '_ros_harness_group', None)
        if group is not None and not getattr(item, '_ros_harness_logged', False):
            item._ros_harness_logged = True
            for name, text in group.logs():
                report.sections.append(('log of %s' % name, text or '(empty)'))
