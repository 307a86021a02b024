"""provenance.json records the command as the user typed it, and no result names the machine's
folders."""

import json
import os
import re
import sys
import zipfile
from pathlib import Path
from types import SimpleNamespace

import pytest

import jaxlander
from jaxlander.provenance import command_line, provenance, recorded_path

PACKAGE = Path(jaxlander.__file__).parent
PYTHON = os.path.basename(sys.executable)
NO_SPEC = SimpleNamespace(__spec__=None)


def ran_with_m(name: str):
    return SimpleNamespace(__spec__=SimpleNamespace(name=name))


def test_python_m_is_recorded_as_the_module_not_its_file():
    argv = [str(PACKAGE / "__main__.py"), "train", "dqn", "--seeds", "0,1"]
    assert (
        command_line(argv, ran_with_m("jaxlander.__main__"))
        == f"{PYTHON} -m jaxlander train dqn --seeds 0,1"
    )
    argv = [str(PACKAGE / "sweep" / "__main__.py"), "forces", "--quick"]
    assert (
        command_line(argv, ran_with_m("jaxlander.sweep.__main__"))
        == f"{PYTHON} -m jaxlander.sweep forces --quick"
    )
    argv = [str(PACKAGE / "bench" / "__main__.py"), "env"]
    assert (
        command_line(argv, ran_with_m("jaxlander.bench.__main__"))
        == f"{PYTHON} -m jaxlander.bench env"
    )


@pytest.mark.slow
def test_without_a_spec_a_package_main_path_still_maps_to_its_module():
    """A process started by multiprocessing keeps the parent's argv but not its __main__ spec."""
    argv = [str(PACKAGE / "sweep" / "__main__.py"), "paper"]
    assert command_line(argv, NO_SPEC) == f"{PYTHON} -m jaxlander.sweep paper"


def test_scripts_console_scripts_and_quoting(tmp_path):
    assert command_line(["run.py", "a", "b c"], NO_SPEC) == f"{PYTHON} run.py a 'b c'"
    script = tmp_path / "jaxlander"
    script.write_text("#!/bin/sh\n")
    script.chmod(0o755)
    assert command_line([str(script), "train", "sarsa"], NO_SPEC) == "jaxlander train sarsa"


# No record names the machine's folders: a result must read the same on every machine.
ROOT = PACKAGE.parent
RESULTS = ROOT / "results"
# A path token: an absolute path with at least one folder (/work/..., /tmp/..., /home/...).
ABSOLUTE = re.compile(r"""(?:^|[\s"'`(=,\[])(/[\w.-]+/)""")
TEXT = (".json", ".csv", ".md", ".log", ".txt", ".toml")


def absolute_paths_in(text: str) -> list[str]:
    return ABSOLUTE.findall(text)


def test_absolute_arguments_are_recorded_relative_to_the_repository_or_as_outside(tmp_path):
    argv = [
        str(PACKAGE / "__main__.py"),
        "train",
        "sarsa",
        "--out",
        str(ROOT / "results" / "forces"),
        f"--resume={ROOT / 'results' / 'forces'}",
        str(tmp_path / "mine" / "agent.npz"),
        "rel/path",
    ]
    assert command_line(argv, NO_SPEC) == (
        f"{PYTHON} -m jaxlander train sarsa --out results/forces "
        f"--resume=results/forces '<outside>/agent.npz' rel/path"
    )


def test_a_module_file_as_python_m_records_it_is_recorded_as_the_module():
    """`python -m jaxlander.cli.sweep_cli` puts the module's absolute path in sys.argv[0]."""
    argv = [str(PACKAGE / "cli" / "sweep_cli.py"), "forces"]
    assert command_line(argv, NO_SPEC) == f"{PYTHON} -m jaxlander.cli.sweep_cli forces"


def test_scripts_outside_the_repository_name_no_folder(tmp_path):
    script = tmp_path / "w5" / "pv.py"
    assert (
        command_line([str(script), "--out", str(tmp_path / "x.json")], NO_SPEC)
        == f"{PYTHON} '<outside>/pv.py' --out '<outside>/x.json'"
    )


def test_recorded_path_inside_the_working_directory_is_relative_to_it(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert recorded_path(tmp_path / "runs" / "a") == "runs/a"
    assert (
        recorded_path(ROOT / "sweeps" / "forces.toml") == "sweeps/forces.toml"
    )  # the repository first
    assert recorded_path("../typed/as/is") == "../typed/as/is"


def test_a_provenance_record_names_no_absolute_path(tmp_path, monkeypatch):
    """Every writer records through provenance(): the command and any path among its fields."""
    monkeypatch.setitem(sys.modules, "__main__", NO_SPEC)  # as a multiprocessing worker sees it
    monkeypatch.setattr(
        sys,
        "argv",
        [
            str(PACKAGE / "sweep" / "__main__.py"),
            "forces",
            "--out",
            str(ROOT / "results" / "forces"),
            "--store",
            str(tmp_path / "s"),
        ],
    )
    record = provenance(
        sweep_file=ROOT / "sweeps" / "forces.toml",
        figures=[str(tmp_path / "f.png")],
        nested={"source": str(ROOT / "results" / "agents" / "dqn-64.npz")},
        note="a/b",
    )
    text = json.dumps(record)
    assert absolute_paths_in(text) == [], text
    assert str(ROOT) not in text and str(tmp_path) not in text and str(Path.home()) not in text
    assert record["command"].endswith(
        "-m jaxlander.sweep forces --out results/forces --store '<outside>/s'"
    )
    assert (record["sweep_file"], record["figures"]) == ("sweeps/forces.toml", ["<outside>/f.png"])
    assert record["nested"] == {"source": "results/agents/dqn-64.npz"} and record["note"] == "a/b"


def committed_results() -> list[Path]:
    return sorted(p for p in RESULTS.rglob("*") if p.is_file())


def recorded_text(path: Path) -> str:
    if path.suffix == ".npz":  # an agent: its JSON header (the arrays are numbers)
        with zipfile.ZipFile(path) as z:
            names = [n for n in z.namelist() if n.startswith("__meta__")]
            return "".join(z.read(n).decode("latin-1") for n in names)
    return path.read_text(encoding="utf-8") if path.suffix in TEXT else ""


def test_the_absolute_path_check_sees_what_it_must():
    assert absolute_paths_in('"command": "python /home/me/x.py --out /tmp/a/b"') == [
        "/home/",
        "/tmp/",
    ]
    assert (
        absolute_paths_in("5x4y/7x5y, https://arxiv.org/abs/1, results/forces, '<outside>/a'") == []
    )


def test_no_committed_result_names_an_absolute_path():
    files = committed_results()
    assert files
    found = {
        str(p.relative_to(ROOT)): sorted(set(hits))
        for p in files
        if (hits := absolute_paths_in(recorded_text(p)))
    }
    assert found == {}


# The CPU a result ran on: a DQN's floats can differ between CPUs with other vector extensions.


def test_the_cpu_model_and_its_vector_extensions_are_read_from_cpuinfo():
    from jaxlander.provenance import cpu_description

    x86 = (
        "processor\t: 0\nmodel name\t: AMD EPYC 7B13\nflags\t\t: fpu sse4_2 avx avx2 fma\n\n"
        "processor\t: 1\n"
    )
    assert cpu_description(x86) == {
        "cpu_model": "AMD EPYC 7B13",
        "vector_extensions": ["sse4_2", "avx", "avx2", "fma"],
    }
    arm = "processor\t: 0\nFeatures\t: fp asimd evtstrm sve\nCPU implementer\t: 0x41\n"
    assert cpu_description(arm)["vector_extensions"] == ["asimd", "sve"]


def test_provenance_names_the_cpu_it_ran_on():
    from jaxlander.provenance import machine

    described = machine()
    assert isinstance(described["cpu_model"], str) and described["cpu_model"]
    assert isinstance(described["vector_extensions"], list)
