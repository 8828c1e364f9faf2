"""Every command in the README and docs/ must parse with the real command's parser (so a renamed or
misspelt option, or a wrong choice, fails here), and the cheap ones are run for real. The heavy ones
run for real at small sizes in their own tests: surrogate fit (test_surrogate), rl.train and
rl.evaluate (test_agents), rl.benchmark --quick (test_benchmark), viz.episode (test_viz)."""

import importlib
import re
import shlex

import pytest

from tests.conftest import REPO

DOCS = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
MODULES = {
    "optics_twin.trace",
    "optics_twin.surrogate",
    "rl.train",
    "rl.evaluate",
    "rl.benchmark",
    "viz.layout",
    "viz.episode",
    "optics_twin.calibrate",
    "rl.align",
    "rl.transfer",
    "rl.bluesky_demo",
    "rl.sweep",
}


def documented_commands():
    commands = []
    for doc in DOCS:
        for block in re.findall(r"```[a-z]*\n(.*?)```", doc.read_text(), flags=re.S):
            text = block.replace("\\\n", " ")
            for line in text.splitlines():
                for part in line.split("&&"):
                    tokens = shlex.split(part.split("#")[0]) if part.strip() else []
                    if len(tokens) >= 2 and tokens[0].endswith("python") and tokens[1] == "-m":
                        if tokens[2] in MODULES:
                            module = tokens[2] + (".__main__" if tokens[2] == "optics_twin.calibrate" else "")
                            commands.append((doc.name, module, tokens[3:]))
                        elif tokens[2].startswith("benchmarks."):
                            commands.append((doc.name, tokens[2], tokens[3:]))
                    elif len(tokens) >= 2 and tokens[0].endswith("python") and tokens[1].startswith("benchmarks/"):
                        commands.append((doc.name, tokens[1].removesuffix(".py").replace("/", "."), tokens[2:]))
    return commands


COMMANDS = documented_commands()


def test_the_docs_document_every_command():
    modules = {module.removesuffix(".__main__") for _, module, _ in COMMANDS}
    assert MODULES <= modules, MODULES - modules
    assert len(COMMANDS) >= 25


@pytest.mark.parametrize("doc, module, args", COMMANDS, ids=[f"{d}:{m}:{i}" for i, (d, m, _) in enumerate(COMMANDS)])
def test_documented_command_parses(doc, module, args):
    parser = importlib.import_module(module).build_parser()
    parser.parse_args(args)  # exits (fails the test) on an unknown option or a bad value


CHEAP = [(d, m, a) for d, m, a in COMMANDS if m in ("optics_twin.trace", "viz.layout") and "--rerun" not in a]


@pytest.mark.parametrize("doc, module, args", CHEAP, ids=[f"{d}:{m}:{i}" for i, (d, m, _) in enumerate(CHEAP)])
def test_cheap_documented_command_runs(doc, module, args, tmp_path, monkeypatch):
    monkeypatch.chdir(REPO)
    args = [str(tmp_path / a) if a.endswith((".rrd", ".png")) else a for a in args]
    assert importlib.import_module(module).main(args) == 0
