"""Property-based fuzzing of `ndob excite EXCITE.toml` files (issue 18).

Every generated file must either run (exit 0, `excitation.toml` and `report.md` written,
the reference reading back as a `fourier` table) or be refused with exit 2 and one
`ndob: error:` line that names the file and the key at fault; never a traceback, and
nothing written outside `--out`. The base file is a small valid design (UR5, 2 harmonics,
one restart, two iterations per stage: about a second); each example applies one to three
mutations from `MUTATIONS` (a key deleted, or set to a value of the wrong type, out of
range, of the wrong length, or to another valid value). An example with a mutation that is
certainly invalid must be refused naming one of the mutated keys; one valid mutation
alone must run. Broken files (not TOML, not UTF-8, empty, a folder, missing) are refused
naming the file.
"""

from __future__ import annotations

import math
import shutil
import time
import tomllib
from pathlib import Path

from hypothesis import given
from hypothesis import strategies as st

import fuzz_support as fz

BASE = {
    "model": "ur5",
    "harmonics": 2,
    "base_frequency": 0.5,
    "offset": "middle",
    "margin": 0.1,
    "acceleration_limits": 5.0,
    "seed": 1,
    "restarts": 1,
    "samples_per_period": 12,
    "max_iterations": 2,
    "joint_terms": [],
}
DELETE = object()
RUN, REFUSE = "run", "refuse"
LIMITS = {"lower": [-1.0] * 6, "upper": [1.0] * 6}

#: (key, value or DELETE, outcome, names the refusal may use besides the key).
MUTATIONS: list[tuple[str, object, str, tuple[str, ...]]] = [
    *((k, DELETE, REFUSE, ()) for k in ("model", "harmonics", "base_frequency", "offset",
                                        "margin", "acceleration_limits", "seed")),
    *((k, DELETE, RUN, ()) for k in ("joint_terms", "velocity_limits", "position_limits")),
    ("model", "nope", REFUSE, ()),
    ("model", "scara", REFUSE, ()),
    ("model", "", REFUSE, ()),
    ("model", "missing.urdf", REFUSE, ()),
    ("model", 5, REFUSE, ()),
    ("model", "puma560", REFUSE, ("position_limits",)),
    ("model", "panda", RUN, ()),
    ("harmonics", 1, REFUSE, ()),
    ("harmonics", 0, REFUSE, ()),
    ("harmonics", 21, REFUSE, ()),
    ("harmonics", 2.5, REFUSE, ()),
    ("harmonics", "2", REFUSE, ()),
    ("harmonics", True, REFUSE, ()),
    ("harmonics", 3, RUN, ()),
    ("base_frequency", 0.0, REFUSE, ()),
    ("base_frequency", -1.0, REFUSE, ()),
    ("base_frequency", math.nan, REFUSE, ()),
    ("base_frequency", math.inf, REFUSE, ()),
    ("base_frequency", 1e3, REFUSE, ()),
    ("base_frequency", "x", REFUSE, ()),
    ("base_frequency", [0.5], REFUSE, ()),
    ("base_frequency", 2.0, RUN, ()),
    ("margin", -0.1, REFUSE, ()),
    ("margin", 1.0, REFUSE, ()),
    ("margin", math.nan, REFUSE, ()),
    ("margin", "x", REFUSE, ()),
    ("margin", 0, RUN, ()),
    ("margin", 0.5, RUN, ()),
    ("acceleration_limits", -1.0, REFUSE, ()),
    ("acceleration_limits", 0.0, REFUSE, ()),
    ("acceleration_limits", [], REFUSE, ()),
    ("acceleration_limits", [1.0, 2.0], REFUSE, ()),
    ("acceleration_limits", [[1.0]], REFUSE, ()),
    ("acceleration_limits", "x", REFUSE, ()),
    ("acceleration_limits", math.inf, REFUSE, ()),
    ("acceleration_limits", 1e200, REFUSE, ()),
    ("acceleration_limits", [5.0] * 6, RUN, ()),
    ("acceleration_limits", 1e-3, RUN, ()),
    ("seed", -1, REFUSE, ()),
    ("seed", 1.5, REFUSE, ()),
    ("seed", "x", REFUSE, ()),
    ("seed", 2**62, RUN, ()),
    ("restarts", 0, REFUSE, ()),
    ("restarts", 101, REFUSE, ()),
    ("restarts", 1.5, REFUSE, ()),
    ("restarts", 2, RUN, ()),
    ("samples_per_period", 7, REFUSE, ()),
    ("samples_per_period", 2001, REFUSE, ()),
    ("samples_per_period", "x", REFUSE, ()),
    ("samples_per_period", 16, RUN, ()),
    ("max_iterations", 0, REFUSE, ()),
    ("max_iterations", 10001, REFUSE, ()),
    ("max_iterations", 1, RUN, ()),
    ("joint_terms", ["nope"], REFUSE, ()),
    ("joint_terms", ["viscous", "viscous"], REFUSE, ()),
    ("joint_terms", "viscous", REFUSE, ()),
    ("joint_terms", [1], REFUSE, ()),
    ("joint_terms", ["coulomb", "offset"], RUN, ()),
    ("offset", "centre", REFUSE, ()),
    ("offset", [9.0] * 6, REFUSE, ()),
    ("offset", [0.0] * 5, REFUSE, ()),
    ("offset", math.nan, REFUSE, ()),
    ("offset", [], REFUSE, ()),
    ("offset", True, REFUSE, ()),
    ("offset", 0.0, RUN, ()),
    ("velocity_limits", "x", REFUSE, ()),
    ("velocity_limits", 0.0, REFUSE, ()),
    ("velocity_limits", -1.0, REFUSE, ()),
    ("velocity_limits", [1.0, 2.0], REFUSE, ()),
    ("velocity_limits", math.nan, REFUSE, ()),
    ("velocity_limits", 1.0, RUN, ()),
    ("velocity_limits", "model", RUN, ()),
    ("position_limits", "x", REFUSE, ()),
    ("position_limits", [1.0, 2.0], REFUSE, ()),
    ("position_limits", {"lower": [-1.0] * 6}, REFUSE, ("upper",)),
    ("position_limits", {"lower": 1.0, "upper": 0.0}, REFUSE, ()),
    ("position_limits", {**LIMITS, "extra": 1.0}, REFUSE, ("extra",)),
    ("position_limits", {"lower": [-1.0] * 6, "upper": "x"}, REFUSE, ("upper",)),
    ("position_limits", {"lower": -1e300, "upper": 1e300}, REFUSE, ()),
    ("position_limits", LIMITS, RUN, ()),
    ("position_limits", "model", RUN, ()),
    ("nope", 1.0, REFUSE, ()),
]  # fmt: skip
#: Broken files, refused naming the file.
BROKEN = {
    "not TOML": b"model = = 1\n",
    "not UTF-8": b'model = "ur5\xff"\n',
    "empty": b"",
    "a folder": None,
}


def _write_doc(root: Path, mutations) -> Path:  # type: ignore[no-untyped-def]
    doc = dict(BASE)
    for key, value, _, _ in mutations:
        if value is DELETE:
            doc.pop(key, None)
        else:
            doc[key] = value
    file = root / "scen" / "excite.toml"
    file.parent.mkdir()
    file.write_text(fz.dumps(doc), encoding="utf-8")
    return file


def _output_problems(out: Path) -> list[str]:
    problems = [
        f"{name} not written"
        for name in ("excitation.toml", "report.md")
        if not (out / name).is_file()
    ]
    if not problems:
        ref = tomllib.loads((out / "excitation.toml").read_text())["reference"]
        if ref.get("kind") != "fourier" or not ref.get("a"):
            problems.append(f"excitation.toml is not a fourier [reference]: {ref!r:.200}")
    return problems


def _check(
    mutations, fuzz_dir, suite: str = "excite", file_bytes: bytes | None = None, what: str = ""
) -> None:  # type: ignore[no-untyped-def]
    root = fz.example_root(fuzz_dir)
    (root / "cwd").mkdir()
    (root / "run").mkdir()
    if what:
        file = root / "scen" / "excite.toml"
        file.parent.mkdir()
        if file_bytes is None:
            file.mkdir()
        else:
            file.write_bytes(file_bytes)
    else:
        file = _write_doc(root, mutations)
    out = root / "run" / "out"
    description = what or "; ".join(
        f"{k} = {'<deleted>' if v is DELETE else repr(v)}" for k, v, _, _ in mutations
    )
    refuse = bool(what) or any(o == REFUSE for _, _, o, _ in mutations)
    must_run = not refuse and len(mutations) == 1
    names = {n for k, _, o, extra in mutations if o == REFUSE or not refuse for n in (k, *extra)}
    before = fz.snapshot(root)
    start = time.perf_counter()
    import contextlib

    with contextlib.chdir(root / "cwd"):
        res = fz.call_main(["excite", str(file), "--out", str(out), "--no-figures"])
    problems: list[str] = []
    outside = sorted(fz.snapshot(root, skip=out) - before)
    if outside:
        problems.append(f"wrote outside --out: {outside[:5]}")
    if res.exc is None and res.code == 0:
        outcome = "ran"
        if refuse:
            problems.append("accepted although invalid (exit 0)")
        problems += _output_problems(out)
    else:
        outcome = "refused"
        problems += fz.one_line_problems(res)
        msg = fz.message(res)
        if not problems:
            if must_run:
                problems.append(f"refused although valid: {msg!r}")
            elif not fz.names_file(msg, file):
                problems.append(f"the message does not name the file: {msg!r}")
            elif not what and not any(fz.mentions(msg, n) for n in names):
                problems.append(f"the message names none of {sorted(names)}: {msg!r}")
    if problems:
        outcome = "failed"
    fz.record(suite, outcome, description, time.perf_counter() - start)
    if problems:
        fz.fail(suite, description, problems, "  " + res.brief())
    shutil.rmtree(root, ignore_errors=True)


#: Mutations slow enough (a longer search) that they are tried alone only.
SLOW = {("restarts", 2), ("samples_per_period", 16), ("model", "panda"), ("harmonics", 3)}
FAST = [m for m in MUTATIONS if not any(m[0] == k and m[1] == v for k, v in SLOW)]


@st.composite
def mutation_sets(draw):  # type: ignore[no-untyped-def]
    """One to three mutations of distinct keys."""
    chosen = draw(st.lists(st.sampled_from(FAST), min_size=1, max_size=3, unique_by=lambda m: m[0]))
    return tuple(chosen)


@fz.fuzz_settings(30)
@given(mutations=mutation_sets())
def test_excite_files_run_or_are_refused_naming_the_key(mutations, fuzz_dir) -> None:
    _check(mutations, fuzz_dir)


def test_every_mutation_once(fuzz_dir) -> None:
    for mutation in MUTATIONS:
        _check((mutation,), fuzz_dir)


def test_broken_files_are_refused_naming_the_file(fuzz_dir) -> None:
    for what, data in BROKEN.items():
        _check((), fuzz_dir, file_bytes=data, what=what)
