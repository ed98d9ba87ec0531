"""Every TOML file ndob reads goes through one reader (`ndob._validate.read_toml`): bytes that
are not UTF-8, text that is not TOML, and lists nested beyond the parser's depth are each a
one-line `ConfigError` naming the file, through every loader and the command line."""

from __future__ import annotations

import pytest

from ndob.cli import main
from ndob.errors import ConfigError
from ndob.identify.config import load_identify_file
from ndob.identify.excite.config import load_excite_file
from ndob.identify.tables import read_friction
from ndob.logs.mapping import read_mapping
from ndob.logs.replay_file import load_replay_file
from ndob.scenario.load import load_scenario

LOADERS = [load_scenario, read_mapping, load_replay_file, load_identify_file, load_excite_file, read_friction]  # fmt: skip
BAD = {
    "latin1.toml": (b"name = '\xe9'\n", "not UTF-8 text"),
    "broken.toml": (b"[log\n", "not valid TOML"),
    "deep.toml": (b"a = " + b"[" * 5000 + b"]" * 5000 + b"\n", "nested too deeply"),
}


@pytest.mark.parametrize("loader", LOADERS, ids=lambda f: f.__name__)
@pytest.mark.parametrize("name", sorted(BAD))
def test_a_bad_toml_file_is_one_config_error_naming_it(tmp_path, loader, name):
    content, message = BAD[name]
    path = tmp_path / name
    path.write_bytes(content)
    with pytest.raises(ConfigError, match=message) as err:
        loader(path)
    assert name in str(err.value)


@pytest.mark.parametrize("command", ["run", "replay", "identify", "excite"])
def test_the_commands_report_it_in_one_line(tmp_path, capsys, command):
    path = tmp_path / "deep.toml"
    path.write_bytes(BAD["deep.toml"][0])
    args = [command, str(path)] + ([] if command == "run" else ["--out", str(tmp_path / "o")])
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nested too deeply" in err[0], err
