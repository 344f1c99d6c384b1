"""Packaging as ROS users read it: every module a package's code imports is declared in its
package.xml (a rosdep key, or a package of the workspace or of ROS), or, where no rosdep key
exists, named in requirements.txt as pip only, with the reason; and every data file inside a
package's Python directory is installed by its setup.py (a plain, non-symlink colcon build
would otherwise leave it out; .ci/check_plain_install builds one and loads them).

The imports are read from the sources (ast), not from a list kept beside them: a new import
without its declaration fails here, naming the package, the module and the key to add."""
import ast
import fnmatch
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"

#: third-party import -> its rosdep key (rosdistro rosdep/python.yaml, base.yaml), or None:
#: no key exists, the PyPI distributions given in PIP_ONLY are named in requirements.txt
ROSDEP_KEYS = {
    "numpy": "python3-numpy",
    "scipy": "python3-scipy",
    "yaml": "python3-yaml",
    "sympy": "python3-sympy",
    "matplotlib": "python3-matplotlib",
    "pytest": "python3-pytest",
    "casadi": "casadi-pip",
    "rosbags": "python3-rosbags-pip",
    "mcap": "mcap-ros2-support",          # pip key; mcap-ros2-support requires mcap
    "mcap_ros2": "mcap-ros2-support",
    "lz4": "mcap-ros2-support",           # mcap's own codecs (optional imports)
    "zstandard": "mcap-ros2-support",
    "mujoco": "python3-mujoco-pip",
    "ezc3d": None,
    "dask": None,
    "opensim": None,
}
#: the PyPI distributions of the imports without a rosdep key
PIP_ONLY = {"ezc3d": ["ezc3d"], "dask": ["dask", "distributed"], "opensim": ["opensim"]}
#: imports provided by ROS itself (each is also the name of its package)
ROS_PACKAGES = {"rclpy", "std_msgs", "std_srvs", "sensor_msgs", "trajectory_msgs",
                "geometry_msgs", "builtin_interfaces", "rosgraph_msgs", "visualization_msgs",
                "action_msgs", "ament_index_python"}


def python_packages():
    return sorted(p.parent.name for p in SRC.glob("*/package.xml")
                  if (p.parent / "setup.py").is_file())


def imports(files):
    """Top-level names of the absolute imports in ``files`` (lazy ones inside functions
    included), without the standard library."""
    names = set()
    for f in files:
        for node in ast.walk(ast.parse(f.read_text(), str(f))):
            if isinstance(node, ast.Import):
                names |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
    return names - set(sys.stdlib_module_names)


def declared(pkg):
    """(run, test) dependencies of a package.xml."""
    root = ET.parse(SRC / pkg / "package.xml").getroot()
    run = {e.text.strip() for tag in ("depend", "exec_depend") for e in root.iter(tag)}
    test = {e.text.strip() for e in root.iter("test_depend")}
    return run, test


def pip_only_lines():
    """{distribution: its requirements.txt line} of the lines marked 'pip only'."""
    out = {}
    for line in (ROOT / "requirements.txt").read_text().splitlines():
        req, _, comment = line.partition("#")
        name = re.split(r"[<>=!~\[ ]", req.strip())[0]
        if name and "pip only" in comment:
            out[name] = line
    return out


def missing_declarations(pkg):
    pdir = SRC / pkg
    code = [f for f in (pdir / pkg).rglob("*.py")]
    tests = [f for f in (pdir / "test").rglob("*.py")] if (pdir / "test").is_dir() else []
    # the tests' own helper modules, and those of bench/ they import (whose imports are
    # then the tests' too)
    bench = {f.stem: f for f in (ROOT / "bench").glob("*.py")}
    test_names = imports(tests)
    test_names |= imports([bench[n] for n in test_names & set(bench)])
    local = {f.stem for f in tests} | set(bench) | {pkg}
    code_names = imports(code)
    run, test = declared(pkg)
    pip = pip_only_lines()
    problems = []
    for names, allowed, where in ((code_names, run, "exec_depend"),
                                  (test_names - local - code_names, run | test,
                                   "test_depend")):
        for name in sorted(names - {pkg}):
            if name in python_packages() + ["arm_interfaces"] or name in ROS_PACKAGES:
                if name not in allowed:
                    problems.append(f"{pkg} imports {name}: add <{where}>{name}</{where}>")
                continue
            if name not in ROSDEP_KEYS:
                problems.append(f"{pkg} imports {name}, which tests/test_packaging.py does "
                                "not know: add its rosdep key (or None, pip only) there")
                continue
            key = ROSDEP_KEYS[name]
            if key is not None and key not in allowed:
                problems.append(f"{pkg} imports {name}: add <{where}>{key}</{where}>")
            if key is None:
                for dist in PIP_ONLY[name]:
                    line = pip.get(dist)
                    if line is None or pkg not in line:
                        problems.append(
                            f"{pkg} imports {name} (no rosdep key): requirements.txt needs "
                            f"'{dist}  # pip only (no rosdep key): {pkg} ...' with the reason")
    return problems


@pytest.mark.parametrize("pkg", python_packages())
def test_every_import_is_declared(pkg):
    problems = missing_declarations(pkg)
    assert not problems, "\n".join(problems)


def test_the_checker_finds_an_undeclared_import(tmp_path, monkeypatch):
    """The check can fail: a package whose code imports casadi without declaring it."""
    fake = tmp_path / "src" / "pkg_x"
    (fake / "pkg_x").mkdir(parents=True)
    (fake / "setup.py").write_text("")
    (fake / "package.xml").write_text(
        "<package><name>pkg_x</name><exec_depend>python3-numpy</exec_depend></package>")
    (fake / "pkg_x" / "core.py").write_text(
        "import numpy\n\ndef f():\n    import casadi.tools\n    from ezc3d import c3d\n")
    monkeypatch.setattr(sys.modules[__name__], "SRC", tmp_path / "src")
    problems = missing_declarations("pkg_x")
    assert any("casadi-pip" in p for p in problems), problems
    assert any("ezc3d" in p and "requirements.txt" in p for p in problems), problems
    assert not any("numpy" in p for p in problems)


def package_data_globs(pkg):
    """The package_data globs of a package's setup.py (paths inside its Python package)."""
    text = (SRC / pkg / "setup.py").read_text()
    m = re.search(r"package_data\s*=\s*\{[^:]+:\s*\[([^\]]*)\]", text)
    return re.findall(r"['\"]([^'\"]+)['\"]", m.group(1)) if m else []


@pytest.mark.parametrize("pkg", python_packages())
def test_every_data_file_is_installed(pkg):
    base = SRC / pkg / pkg
    data = [p.relative_to(base).as_posix() for p in base.rglob("*")
            if p.is_file() and p.suffix not in (".py", ".pyc") and "__pycache__" not in p.parts]
    globs = package_data_globs(pkg)
    left = [d for d in data if not any(fnmatch.fnmatch(d, g) for g in globs)]
    assert not left, (f"{pkg}/setup.py's package_data {globs} leaves out {left}: a plain "
                      "colcon build would not install them")
