"""A link at a name `ndob run`, `sweep` or `compare` writes last (the report, the figures) is
refused before any loop compiles or runs: the user learns of it in a second, not after the
work (the writers refuse it too, `ndob.io.files.OutputFolder`)."""

from __future__ import annotations

import contextlib

import pytest

import fuzz_support as fz
import ndob.compare.run
import ndob.io.study
import ndob.sweep.api
import outputs_support as osup

#: Per command, a name written only after the runs, and the call that does the work.
CASES = {
    "run": ("report.md", ndob.io.study, "compile_ahead"),
    "sweep": ("figures", ndob.sweep.api, "run_sweep"),
    "compare": ("compare.md", ndob.compare.run, "run_compare"),
}


@pytest.mark.parametrize("command", sorted(CASES))
def test_a_link_at_a_late_name_is_refused_before_any_work(command, tmp_path, monkeypatch):
    name, module, work = CASES[command]
    called: list[str] = []

    def refuse_to_work(*args, **kwargs):
        called.append(work)
        raise AssertionError(f"{work} was called although --out holds a link")

    monkeypatch.setattr(module, work, refuse_to_work)
    if command == "compare":  # the CLI imports it from the module at call time
        monkeypatch.setattr(ndob.compare.run, "run_compare", refuse_to_work)
    outside = tmp_path / "outside.md"
    outside.write_text("precious\n")
    out = tmp_path / "out"
    link = osup.plant(out, name, outside)
    scenario = tmp_path / "s.toml"
    scenario.write_text(osup.scenario_text(command))
    with contextlib.chdir(tmp_path):
        res = fz.call_main(osup.argv(command, scenario, out), limit=60)
    assert called == [], res.brief()
    assert res.code == 2, res.brief()
    message = fz.message(res)
    assert str(link) in message and "symbolic link" in message, message
    assert outside.read_text() == "precious\n"
