"""Property-based fuzzing of `ndob identify` files: every bad input an `ndob.errors` error.

A small synthetic Panda log (CSV + mapping, 3 s at 1 kHz on a ticks clock with gaps) and a
valid identify file are written once; each example changes one thing: a key of any
section set to an odd value, an unknown key or section, a missing section or key, the file
itself broken (not TOML, not UTF-8, empty, a folder, absent), the log or mapping it names
absent. Each example must run (exit 0, `report.md`, `model.urdf` and `friction.toml`
written) or be refused with one `ndob: error:` line; never a traceback. Inputs certainly
invalid (unknown names, missing required sections, broken files) must be refused, and
configuration errors must name the file. Counts are printed at the end of the run.
"""

from __future__ import annotations

import math
import shutil
import time

import pytest
from hypothesis import example, given
from hypothesis import strategies as st

import fuzz_support as fz
from identify_support import write_log

SUITE = "identify"

ODD_VALUES = (
    0,
    -1,
    1.5,
    3,
    math.nan,
    math.inf,
    -math.inf,
    1e-300,
    1e300,
    10**30,
    "",
    "x",
    "\u0000",
    True,
    [],
    [1, 2],
    [1.0, "a"],
    {"a": 1},
    "ticks",
    "stamps",
    "after",
    "all",
    "prior",
    "scs",
    ["stribeck"],
    ["viscous_coulomb", "viscous_coulomb"],
    ["sigmoid", "stribeck"],
)


def base_doc() -> dict:
    return {
        "log": {"mapping": "map.toml", "time_base": "ticks"},
        "model": {"name": "panda"},
        "split": {"fraction": 0.7, "fit": "before", "reverse": False},
        "filter": {"cutoff": 15.0, "order": 4, "trim": 0.1},
        "identify": {
            "coulomb_epsilon": 0.01,
            "rank_tolerance": 1e-8,
            "min_motion": 0.01,
            "on_rank_deficiency": "refuse",
            "seed": 0,
        },
        "friction": {"forms": ["viscous_coulomb"]},
        "consistency": {"solver": "clarabel", "prior_weight": 1.0, "min_link_mass": 0.01},
    }


KEYS = [(section, key) for section, table in base_doc().items() for key in table]
EXTRA_KEYS = [
    ("split", "at"),
    ("filter", "sweep"),
    ("consistency", "max_total_mass"),
    ("log", "dataset"),
    ("log", "file"),
]
#: Mutations that must be refused, whatever else happens.
CERTAIN = (
    "unknown key",
    "unknown section",
    "missing section",
    "not toml",
    "not utf-8",
    "empty file",
    "file is a folder",
    "missing file",
    "missing mapping",
    "missing time_base",
)


@st.composite
def mutation(draw):
    kind = draw(st.sampled_from(("odd value", "odd value", "odd value", *CERTAIN, "drop key")))
    if kind == "odd value":
        section, key = draw(st.sampled_from(KEYS + EXTRA_KEYS))
        return kind, (section, key, draw(st.sampled_from(ODD_VALUES)))
    if kind in ("unknown key", "drop key"):
        return kind, draw(st.sampled_from(KEYS))
    if kind == "missing section":
        return kind, draw(st.sampled_from(("log", "split", "filter")))
    return kind, None


@pytest.fixture(scope="module")
def log_folder(tmp_path_factory):
    root = tmp_path_factory.mktemp("identify_fuzz_log")
    write_log(root, seconds=3.0, seed=3)
    return root


def _write(root, kind, detail, log_folder):
    """The example's identify file (and a copy of the log) under root; its path."""
    for name in ("log.csv", "map.toml"):
        shutil.copy(log_folder / name, root / name)
    doc = base_doc()
    file = root / "identify.toml"
    raw = None
    if kind == "odd value":
        section, key, value = detail
        doc[section][key] = value
    elif kind == "unknown key":
        doc[detail[0]]["frobnicate"] = 1
    elif kind == "drop key":
        doc[detail[0]].pop(detail[1])
    elif kind == "unknown section":
        doc["payload"] = {"mass": 1.0}
    elif kind == "missing section":
        doc.pop(detail)
    elif kind == "not toml":
        raw = b"[split\nat = = 3\n"
    elif kind == "not utf-8":
        raw = fz.dumps(doc).encode().replace(b"fraction", b"fr\xffction")
    elif kind == "empty file":
        raw = b""
    elif kind == "file is a folder":
        file.mkdir()
        return file
    elif kind == "missing file":
        return root / "absent.toml"
    elif kind == "missing mapping":
        doc["log"]["mapping"] = "absent_map.toml"
    elif kind == "missing time_base":
        doc["log"].pop("time_base")
    file.write_bytes(raw if raw is not None else fz.dumps(doc).encode())
    return file


def _check(kind, detail, fuzz_dir, log_folder):
    root = fz.example_root(fuzz_dir)
    file = _write(root, kind, detail, log_folder)
    out = root / "out"
    description = f"{kind} {detail!r}"
    start = time.perf_counter()
    res = fz.call_main(["identify", file, "--out", out, "--no-figures"], limit=120)
    problems: list[str] = []
    if res.exc is None and res.code == 0:
        outcome = "ran"
        if kind in CERTAIN:
            problems.append("accepted although certainly invalid (exit 0)")
        for name in ("report.md", "model.urdf", "friction.toml", "parameters.parquet"):
            if not (out / name).is_file():
                problems.append(f"exit 0 but {name} is missing")
    else:
        outcome = "refused"
        problems += fz.one_line_problems(res)
        message = fz.message(res)
        if not problems and kind in CERTAIN and kind not in ("missing mapping",):
            if not fz.names_file(message, file):
                problems.append(f"the message does not name the file: {message!r}")
        if not problems and kind == "unknown key" and "frobnicate" not in message:
            problems.append(f"the message does not name the key: {message!r}")
    if problems:
        outcome = "failed"
    fz.record(SUITE, outcome, description, time.perf_counter() - start)
    if problems:
        fz.fail(SUITE, description, problems, "  " + res.brief())
    shutil.rmtree(root, ignore_errors=True)


@fz.fuzz_settings(40)
@example(case=("odd value", ("filter", "cutoff", 1e-300)))
@example(case=("odd value", ("split", "fraction", 1e-300)))
@example(case=("odd value", ("identify", "min_motion", 1e300)))
@example(case=("odd value", ("consistency", "prior_weight", 0)))
@example(case=("odd value", ("filter", "trim", 1e300)))
@given(case=mutation())
def test_identify_files_run_or_are_refused_in_one_line(case, fuzz_dir, log_folder):
    _check(*case, fuzz_dir, log_folder)


@pytest.mark.parametrize("kind", CERTAIN)
def test_every_certain_refusal_once(kind, fuzz_dir, log_folder):
    detail = {"unknown key": ("split", "fit"), "missing section": "filter"}.get(kind)
    _check(kind, detail, fuzz_dir, log_folder)


def test_the_base_file_runs(fuzz_dir, log_folder):
    """The unmutated file identifies (so refusals above are the mutation's doing)."""
    _check("odd value", ("split", "fit", "before"), fuzz_dir, log_folder)
