"""Controllers and plant models from outside the package, on the command line: ``--plugin
MODULE_OR_PATH`` (a dotted module or a .py file, before or after the verb) and the entry points
of installed distributions (groups hydroservo.controllers and hydroservo.plants).

Apart from the one test that runs examples/plugins/pvf.py in a fresh process, the plugins
here only register (nothing is compiled): the parser's choices show what is registered.
"""

from __future__ import annotations

import ast
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import hydroservo
import hydroservo.plugins as plugins
from hydroservo import registry
from hydroservo.cli import main
from hydroservo.cli.app import plugin_specs

ROOT = Path(__file__).resolve().parent.parent
PVF_FILE = ROOT / "examples" / "plugins" / "pvf.py"

# A plugin that registers a controller (its kernels are never called, so never compiled).
CONTROLLER_PLUGIN = '''
from typing import NamedTuple

from numba import njit

import hydroservo as hs
from hydroservo.fields import ParamSet, param, paramset


@paramset
class {cls}(ParamSet):
    """u = k·(x_d − y)."""

    k: float = param(1.0, "nonnegative", unit="V/m", doc="Gain.")


class {cls}Tag(NamedTuple):
    pass


@njit
def init(st, cp, y0):
    st[0] = 0.0


@njit
def step(st, cp, y, p_meas, xd, xd1, xd2, xd3, dt):
    return cp[0] * (xd - y), xd - y, 0.0, 0


hs.register_controller("{name}", {cls}, {cls}Tag, init, step, state_size=1, description="{name} plugin")
'''

PLANT_PLUGIN = '''
from typing import NamedTuple

import hydroservo as hs
from hydroservo.plants import cylinder


class DemoPlant(cylinder.PlantParams):
    """The paper's plant under another name."""


class DemoPlantTag(NamedTuple):
    pass


hs.register_plant("{name}", DemoPlant, DemoPlantTag, cylinder.sample_step, description="a plugin plant")
'''


def run_cli(argv, capsys):
    """(exit code, stdout, stderr) of main(argv), SystemExit included (--help)."""
    try:
        code = main(argv)
    except SystemExit as exc:
        code = 0 if exc.code is None else exc.code
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.fixture
def cleanup():
    """Names registered and modules imported by a test are removed after it."""
    names, modules = [], []
    yield names, modules
    for name in names:
        if name in registry.controllers():
            registry.unregister_controller(name)
        registry._PLANTS.pop(name, None)  # plants have no public unregister (only tests need it)
    for module in modules:
        sys.modules.pop(module, None)


def write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    return path


# --------------------------------------------------------------------------- --plugin


def test_plugin_specs_are_found_before_the_parser_exists():
    argv = ["--plugin", "a.b", "run", "--plugin=c.py", "--case", "sine2", "--", "--plugin", "ignored"]
    assert plugin_specs(argv) == ["a.b", "c.py"]
    assert plugin_specs(["run", "--plugin"]) == []  # argparse reports the missing value


def test_the_example_plugin_runs_from_a_fresh_process(tmp_path):
    """The issue's command, as a user types it: a relative .py path, then the verb's outputs."""
    (tmp_path / "examples" / "plugins").mkdir(parents=True)
    (tmp_path / "examples" / "plugins" / "pvf.py").write_text(PVF_FILE.read_text(encoding="utf-8"))
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(Path(hydroservo.__file__).resolve().parents[1]),
                                         env.get("PYTHONPATH", "")])
    proc = subprocess.run([sys.executable, "-m", "hydroservo", "run", "--plugin", "examples/plugins/pvf.py",
                           "--controller", "pvf", "--case", "sine2", "--duration", "2"],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("PVF on sine2") and proc.stderr == ""
    out = tmp_path / "results" / "run-sine2-pvf-default-T2"
    for name in ("timeseries.csv", "timeseries.npz", "metrics.json", "tracking.png"):
        assert (out / name).stat().st_size > 0, name
    record = json.loads((out / "metrics.json").read_text())
    assert record["run"]["controller"] == "pvf" and record["run"]["plugins"] == ["examples/plugins/pvf.py"]
    assert record["completed"] is True


@pytest.mark.parametrize("where", ["before", "after"])
def test_plugin_path_registers_for_every_verb(where, tmp_path, capsys, cleanup):
    path = write(tmp_path / "k_plugin.py", CONTROLLER_PLUGIN.format(cls="KPath", name="kpath"))
    cleanup[0].append("kpath")
    plugin = ["--plugin", str(path)]
    for verb in ("run", "tune"):
        argv = plugin + [verb, "--help"] if where == "before" else [verb, "--help"] + plugin
        code, out, err = run_cli(argv, capsys)
        assert code == 0 and err == ""
        assert "kpath" in out.split("--controller")[1], verb  # one of the choices
    assert "kpath" in registry.controllers()


def test_plugin_dotted_module(tmp_path, capsys, monkeypatch, cleanup):
    write(tmp_path / "demo_dotted_plugin" / "__init__.py", "")
    write(tmp_path / "demo_dotted_plugin" / "ctrl.py", CONTROLLER_PLUGIN.format(cls="KDotted", name="kdotted"))
    monkeypatch.syspath_prepend(str(tmp_path))
    cleanup[0].append("kdotted")
    cleanup[1].extend(["demo_dotted_plugin", "demo_dotted_plugin.ctrl"])
    code, out, err = run_cli(["--plugin", "demo_dotted_plugin.ctrl", "run", "--help"], capsys)
    assert code == 0 and err == ""
    assert "kdotted = kdotted plugin" in " ".join(out.split())  # the --controller help names it
    # a config file has its table, like a built-in's
    from hydroservo.config import load_config

    cfg = write(tmp_path / "k.toml", "[kdotted]\nk = 3.0\n")
    assert load_config(cfg).controller("kdotted").k == 3.0


def test_plugin_plant_model(tmp_path, capsys, cleanup):
    path = write(tmp_path / "plant_plugin.py", PLANT_PLUGIN.format(name="demo_plant"))
    cleanup[0].append("demo_plant")
    code, out, err = run_cli(["run", "--plugin", str(path), "--help"], capsys)
    assert code == 0 and err == ""
    assert "demo_plant" in out.split("--plant-model")[1].split("--delay")[0]


@pytest.mark.parametrize("body, needle", [
    ("x = 1 / 0\n", "it raised on import: ZeroDivisionError: division by zero"),
    ("import sys\nsys.exit(3)\n", "it raised on import: SystemExit: 3"),
    ("import no_such_dependency_xyz\n", "ModuleNotFoundError: No module named 'no_such_dependency_xyz'"),
    ("def broken(:\n", "SyntaxError"),
])
def test_a_broken_plugin_is_one_line_and_exit_2(body, needle, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = write(tmp_path / "broken_plugin.py", body)
    for argv in (["run", "--plugin", str(path), "--case", "sine2", "--controller", "fofa"],
                 ["--plugin", str(path), "check-gains"]):
        code, out, err = run_cli(argv, capsys)
        assert code == 2
        assert len(err.strip().splitlines()) == 1, err
        assert err.startswith(f"hydroservo: error: plugin {path}: ") and needle in err, err
        assert "Traceback" not in err and out == ""
    assert not (tmp_path / "results").exists()
    assert not any(m.startswith("hydroservo_plugin_broken") for m in sys.modules)


@pytest.mark.parametrize("spec, needle", [
    ("no_such_plugin_module", "no module named 'no_such_plugin_module'"),
    ("missing/plugin.py", "no such file"),
])
def test_a_missing_plugin_is_one_line_and_exit_2(spec, needle, capsys):
    code, out, err = run_cli(["run", "--plugin", spec, "--case", "sine2", "--controller", "fofa"], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1 and needle in err and spec in err


def test_a_plugin_file_is_loaded_once(tmp_path, cleanup):
    path = write(tmp_path / "once_plugin.py", CONTROLLER_PLUGIN.format(cls="KOnce", name="konce"))
    cleanup[0].append("konce")
    first = plugins.load_plugin(path)
    assert plugins.load_plugins([str(path), tmp_path / "." / "once_plugin.py"]) == [first, first]
    assert registry.controllers()["konce"].cls is first.KOnce
    assert first.__name__ == "hydroservo_plugin_once_plugin" and sys.modules[first.__name__] is first


# --------------------------------------------------------------------------- entry points


def make_distribution(root: Path, name: str, entry_points: str) -> None:
    """An installed distribution, as pip leaves it: NAME-1.0.dist-info with entry_points.txt."""
    info = root / f"{name}-1.0.dist-info"
    write(info / "METADATA", f"Metadata-Version: 2.1\nName: {name}\nVersion: 1.0\n")
    write(info / "entry_points.txt", entry_points)


def test_entry_points_register_and_a_broken_one_is_one_warning(tmp_path, capsys, monkeypatch, cleanup):
    write(tmp_path / "demo_ep_ctrl.py", CONTROLLER_PLUGIN.format(cls="KEntry", name="kentry"))
    write(tmp_path / "demo_ep_plant.py", PLANT_PLUGIN.format(name="ep_plant"))
    write(tmp_path / "demo_ep_broken.py", "raise RuntimeError('this plugin is broken')\n")
    make_distribution(tmp_path, "demo_hydroservo_plugins", """
        [hydroservo.controllers]
        kentry = demo_ep_ctrl
        broken = demo_ep_broken

        [hydroservo.plants]
        ep_plant = demo_ep_plant:DemoPlant
    """)
    monkeypatch.syspath_prepend(str(tmp_path))
    cleanup[0].extend(["kentry", "ep_plant"])
    cleanup[1].extend(["demo_ep_ctrl", "demo_ep_plant", "demo_ep_broken"])

    code, out, err = run_cli(["run", "--help"], capsys)
    assert code == 0
    assert "kentry" in out.split("--controller")[1] and "ep_plant" in out.split("--plant-model")[1]
    assert err.splitlines() == [
        "hydroservo: warning: plugin 'broken' (demo_ep_broken, entry point of demo_hydroservo_plugins in "
        "hydroservo.controllers) is not loaded: RuntimeError: this plugin is broken; skipped"]
    # the CLI still works, a plugin's controller included, and the broken one warns each time
    code, out, err = run_cli(["tune", "--controller", "kentry", "--help"], capsys)
    assert code == 0 and err.count("\n") == 1 and "Traceback" not in err


def test_load_entry_points_reads_the_groups(monkeypatch, cleanup):
    """The library call, with importlib.metadata's answer replaced."""
    from importlib.metadata import EntryPoint

    seen = []

    def fake(group):
        seen.append(group)
        if group == "hydroservo.controllers":
            return [EntryPoint("ok", "json", group), EntryPoint("bad", "no_such_module_xyz:thing", group)]
        return []

    monkeypatch.setattr(plugins, "_entry_points", fake)
    failures = plugins.load_entry_points()
    assert seen == list(plugins.GROUPS)
    assert [(f.name, f.group) for f in failures] == [("bad", "hydroservo.controllers")]
    assert "ModuleNotFoundError" in failures[0].error and "no_such_module_xyz" in str(failures[0])


# --------------------------------------------------------------------------- the package's layout


def test_cli_modules_are_short_and_import_no_cycle():
    cli = Path(hydroservo.__file__).resolve().parent / "cli"
    imports = {}
    for path in sorted(cli.glob("*.py")):
        text = path.read_text(encoding="utf-8")
        assert len(text.splitlines()) <= 400, path.name
        deps = set()
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.ImportFrom) and node.level == 1:
                deps |= {node.module.split(".")[0]} if node.module else {a.name for a in node.names}
        imports[path.stem] = deps
    for module, deps in imports.items():
        if module not in ("__init__", "app"):
            assert "app" not in deps, f"cli/{module}.py imports app"
            own = {d for d in deps if d.startswith(f"{module}_")}  # a command's own helper module, e.g. run_naming
            assert deps - own <= {"common"}, f"cli/{module}.py imports {deps - own - {'common'}}"
            assert all(imports.get(d, set()) <= {"common"} for d in own), f"a helper of cli/{module}.py imports more"
    assert "common" not in imports["common"] and not imports["common"]
