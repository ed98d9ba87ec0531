"""Shared machinery of the fuzz suite (`test_fuzz_*.py`) and of `test_bad_input.py`.

- `dumps`: a tiny TOML writer (dicts, lists, str, float, int, bool; `nan`, `inf`, `-inf`);
- `base_doc`: a bundled scenario parsed to a dict, made short (0.05 s, Python path);
- `call_main`: `ndob.cli.main(argv)` in-process, with stdout/stderr captured (Python and file
  descriptor level), a wall-clock limit (`signal.setitimer`) and an address-space limit
  (`RLIMIT_AS`, so that a runaway allocation is a `MemoryError`, not an OOM kill);
- `run_scenario_text`: one scenario run in its own folder, classified as "ran" (exit 0 and
  every output written), "refused" (exit 2, one `ndob: error:` line naming the key and the
  file) or "failed" (anything else), with a check that nothing was written outside `--out`;
- the outcome counters printed at the end of the run (`pytest_terminal_summary` in
  conftest.py) and written as JSON (`summary_path`).

`NDOB_FUZZ_COLLECT=1` records failures instead of raising them, so that one run lists every
failing input (printed in the terminal summary) rather than the first of each test.
"""

from __future__ import annotations

import contextlib
import copy
import functools
import hashlib
import io
import json
import math
import os
import re
import resource
import shutil
import signal
import sys
import tempfile
import time
import tomllib
import traceback
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hypothesis import HealthCheck, Phase, settings

# --------------------------------------------------------------------------- settings

#: Seconds one example may take before it counts as a hang.
EXAMPLE_LIMIT = float(os.environ.get("NDOB_FUZZ_LIMIT", "30"))
#: Bytes of address space an example may add to the test process.
MEMORY_HEADROOM = 3 << 30
COLLECT = os.environ.get("NDOB_FUZZ_COLLECT") == "1"
#: Print every scenario example (outcome, seconds, mutation) to the real stderr.
VERBOSE = os.environ.get("NDOB_FUZZ_VERBOSE") == "1"
#: Multiplies every max_examples (NDOB_FUZZ_SCALE=4 for a longer hunt).
SCALE = float(os.environ.get("NDOB_FUZZ_SCALE", "1"))


def fuzz_settings(max_examples: int) -> settings:
    """Reproducible, no shrinking (an example is already one described mutation), no deadline."""
    return settings(
        max_examples=max(1, int(max_examples * SCALE)),
        deadline=None,
        derandomize=True,
        database=None,
        phases=(Phase.explicit, Phase.generate),
        suppress_health_check=[
            HealthCheck.too_slow,
            HealthCheck.data_too_large,
            HealthCheck.filter_too_much,
            HealthCheck.function_scoped_fixture,
        ],
        print_blob=False,
    )


# --------------------------------------------------------------------------- counters

COUNTS: dict[str, dict[str, int]] = {}
DISTINCT: dict[str, set[str]] = {}
FAILURES: list[dict[str, Any]] = []
SECONDS: dict[str, float] = {}
SUMMARY_PATH: list[Path] = []


def record(suite: str, outcome: str, identity: str, seconds: float = 0.0) -> None:
    """Count one example of `suite` ("ran", "refused" or "failed"); `identity` is its input."""
    COUNTS.setdefault(suite, {"ran": 0, "refused": 0, "failed": 0})
    COUNTS[suite][outcome] = COUNTS[suite].get(outcome, 0) + 1
    DISTINCT.setdefault(suite, set()).add(
        hashlib.sha256(identity.encode("utf-8", "replace")).hexdigest()
    )
    SECONDS[suite] = SECONDS.get(suite, 0.0) + seconds


def fail(
    suite: str, description: str, problems: Sequence[str], detail: str = "", strict: bool = False
) -> None:
    """Report a failing example: raise (default, or always when `strict`), or collect it
    (`NDOB_FUZZ_COLLECT=1`)."""
    text = f"[{suite}] {description}\n  -> " + "\n  -> ".join(problems)
    if detail:
        text += "\n" + detail
    if not strict:
        FAILURES.append(
            {"suite": suite, "input": description, "problems": list(problems), "detail": detail}
        )
    if strict or not COLLECT:
        raise AssertionError(text)


def summary() -> dict[str, Any]:
    suites = {
        name: {
            **counts,
            "distinct_inputs": len(DISTINCT.get(name, ())),
            "seconds": round(SECONDS.get(name, 0.0), 2),
        }
        for name, counts in sorted(COUNTS.items())
    }
    total = {k: sum(s.get(k, 0) for s in COUNTS.values()) for k in ("ran", "refused", "failed")}
    total["distinct_inputs"] = sum(len(v) for v in DISTINCT.values())
    return {"suites": suites, "total": total, "failures": FAILURES}


def write_summary(reporter: Any, basetemp: Path | None = None) -> None:
    """Print the counts (and, collecting, the failures); write them as JSON under `basetemp`."""
    if not COUNTS:
        return
    if not SUMMARY_PATH and basetemp is not None:
        SUMMARY_PATH.append(basetemp / "fuzz_summary.json")
    data = summary()
    reporter.write_sep("=", "ndob fuzz suite: outcomes")
    reporter.write_line(
        f"{'suite':<28}{'ran':>7}{'refused':>9}{'failed':>8}{'distinct':>10}{'s':>8}"
    )
    for name, s in data["suites"].items():
        reporter.write_line(
            f"{name:<28}{s['ran']:>7}{s['refused']:>9}{s['failed']:>8}{s['distinct_inputs']:>10}{s['seconds']:>8.1f}"
        )
    t = data["total"]
    reporter.write_line(
        f"{'total':<28}{t['ran']:>7}{t['refused']:>9}{t['failed']:>8}{t['distinct_inputs']:>10}"
    )
    if COLLECT and FAILURES:
        reporter.write_sep("-", f"{len(FAILURES)} failing inputs (NDOB_FUZZ_COLLECT=1)")
        for f in FAILURES:
            reporter.write_line(f"[{f['suite']}] {f['input']}")
            for p in f["problems"]:
                reporter.write_line(f"    -> {p}")
    chosen = os.environ.get("NDOB_FUZZ_SUMMARY") or (SUMMARY_PATH[0] if SUMMARY_PATH else None)
    if chosen is None:
        return
    path = Path(chosen)
    with contextlib.suppress(OSError):
        path.write_text(json.dumps(data, indent=2, default=str))
        reporter.write_line(f"fuzz summary written to {path}")


# --------------------------------------------------------------------------- TOML writer


@dataclass(frozen=True)
class Deep:
    """A list nested `depth` levels around `leaf`, written without recursion."""

    depth: int
    leaf: Any = 1.0

    def __repr__(self) -> str:
        return f"[[[...{self.depth} levels...[{self.leaf!r}]...]]]"


_BARE = re.compile(r"^[A-Za-z0-9_-]+$")
_ESCAPES = {
    "\\": "\\\\",
    '"': '\\"',
    "\b": "\\b",
    "\t": "\\t",
    "\n": "\\n",
    "\f": "\\f",
    "\r": "\\r",
}


def toml_string(text: str) -> str:
    out = []
    for ch in text:
        if ch in _ESCAPES:
            out.append(_ESCAPES[ch])
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04X}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def toml_key(key: str) -> str:
    return key if _BARE.match(key) else toml_string(key)


def toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return toml_string(value)
    if isinstance(value, Deep):
        return "[" * value.depth + toml_value(value.leaf) + "]" * value.depth
    if isinstance(value, list | tuple):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return (
            "{" + ", ".join(f"{toml_key(str(k))} = {toml_value(v)}" for k, v in value.items()) + "}"
        )
    raise TypeError(f"cannot write {type(value).__name__} as TOML")


def _is_table_array(value: Any) -> bool:
    return isinstance(value, list) and bool(value) and all(isinstance(v, dict) for v in value)


def _emit_table(lines: list[str], prefix: list[str], table: dict[str, Any]) -> None:
    """Scalars (and inline values) first, then sub-tables and arrays of tables."""
    subtables = []
    for key, value in table.items():
        if isinstance(value, dict) or _is_table_array(value):
            subtables.append((key, value))
        else:
            lines.append(f"{toml_key(str(key))} = {toml_value(value)}")
    for key, value in subtables:
        name = ".".join(toml_key(p) for p in [*prefix, str(key)])
        if isinstance(value, dict):
            lines += ["", f"[{name}]"]
            _emit_table(lines, [*prefix, str(key)], value)
        else:
            for item in value:
                lines += ["", f"[[{name}]]"]
                _emit_table(lines, [*prefix, str(key)], item)


def dumps(doc: dict[str, Any]) -> str:
    """`doc` as TOML text (round-trips through `tomllib.loads`)."""
    lines: list[str] = []
    _emit_table(lines, [], doc)
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------- bases


SHORT = 0.05
BASES = ("paper_scara", "panda_payload", "puma560_payload", "stanford_payload", "scara_mujoco")


@functools.cache
def _base(name: str) -> dict[str, Any]:
    from ndob.scenario import bundled_scenario

    path = bundled_scenario(name)
    doc = tomllib.loads(path.read_text())
    doc["simulation"]["duration"] = SHORT
    doc["simulation"]["path"] = "python"
    if doc["plant"].get("mjcf"):
        doc["plant"]["mjcf"] = str((path.parent / doc["plant"]["mjcf"]).resolve())
    if "sweep" in doc:
        doc["sweep"].update(samples=2, chunk_size=2, keep_timeseries=[0])
    return doc


def base_doc(name: str = "paper_scara") -> dict[str, Any]:
    """A fresh copy of bundled scenario `name`, 0.05 s long, on the Python path."""
    return copy.deepcopy(_base(name))


def joints(doc: dict[str, Any]) -> int:
    ref = doc["reference"]
    for key in ("amplitude", "goal", "final"):
        if isinstance(ref.get(key), list):
            return len(ref[key])
    return 4


def short_text(
    name: str = "paper_scara", duration: float = SHORT, **sections: dict[str, Any]
) -> str:
    """TOML of a short bundled scenario with some keys overridden: section=dict(key=value)."""
    doc = base_doc(name)
    doc["simulation"]["duration"] = duration
    for section, values in sections.items():
        doc.setdefault(section, {}).update(values)
    return dumps(doc)


# --------------------------------------------------------------------------- running main


class Hang(BaseException):
    """Raised by the timer when an example overruns its wall-clock limit."""


@contextlib.contextmanager
def time_limit(seconds: float) -> Iterator[None]:
    def on_alarm(signum: int, frame: Any) -> None:
        raise Hang(f"no answer within {seconds:g} s")

    old = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def _vm_size() -> int:
    with contextlib.suppress(OSError, ValueError, IndexError):
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmSize:"):
                return int(line.split()[1]) * 1024
    return 0


@contextlib.contextmanager
def memory_guard(headroom: int = MEMORY_HEADROOM) -> Iterator[None]:
    """Lower the soft RLIMIT_AS to what the process uses plus `headroom`, restore it after."""
    try:
        soft, hard = resource.getrlimit(resource.RLIMIT_AS)
        size = _vm_size()
        limit = size + headroom
        if not size or (hard != resource.RLIM_INFINITY and limit > hard):
            raise ValueError
        resource.setrlimit(resource.RLIMIT_AS, (limit, hard))
    except (ValueError, OSError):
        yield
        return
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


@contextlib.contextmanager
def _capture_fd(fd: int) -> Iterator[list[str]]:
    """What is written to file descriptor `fd` (C libraries print there), as one string."""
    holder: list[str] = []
    with tempfile.TemporaryFile() as spool:
        saved = os.dup(fd)
        os.dup2(spool.fileno(), fd)
        try:
            yield holder
        finally:
            with contextlib.suppress(Exception):
                sys.stdout.flush()
                sys.stderr.flush()
            os.dup2(saved, fd)
            os.close(saved)
            spool.seek(0)
            holder.append(spool.read().decode("utf-8", "replace"))


@dataclass
class CliResult:
    argv: list[str]
    code: int | None
    stdout: str
    stderr: str
    exc: BaseException | None = None
    tb: str = ""
    seconds: float = 0.0

    @property
    def lines(self) -> list[str]:
        return [line for line in self.stderr.splitlines() if line.strip()]

    def exception_summary(self) -> str:
        if self.exc is None:
            return ""
        frames = traceback.extract_tb(self.exc.__traceback__)
        ours = [f for f in frames if "/ndob/" in f.filename.replace(os.sep, "/")]
        where = ours[-1] if ours else (frames[-1] if frames else None)
        loc = f" at {Path(where.filename).name}:{where.lineno} in {where.name}" if where else ""
        return f"{type(self.exc).__name__}: {str(self.exc)[:300]}{loc}"

    def brief(self) -> str:
        head = f"exit {self.code}" if self.exc is None else f"exception {self.exception_summary()}"
        err = self.stderr.strip()
        if len(err) > 600:
            err = err[:300] + " ... " + err[-300:]
        return f"{head}; {self.seconds:.2f} s; stderr: {err!r}"


def call_main(argv: Sequence[str], limit: float = EXAMPLE_LIMIT) -> CliResult:
    """`ndob.cli.main(argv)` with captured output and bounded time and memory."""
    from ndob.cli import main

    argv = [str(a) for a in argv]
    out, err = io.StringIO(), io.StringIO()
    code: int | None = None
    exc: BaseException | None = None
    tb = ""
    start = time.perf_counter()
    with _capture_fd(2) as fd_err, _capture_fd(1) as fd_out:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                with memory_guard(), time_limit(limit):
                    code = main(argv)
            except SystemExit as e:  # argparse
                code = e.code if isinstance(e.code, int) else 2
                exc = None if code == 2 else e
                if exc is not None:
                    tb = traceback.format_exc()
            except BaseException as e:
                exc = e
                tb = traceback.format_exc()
    seconds = time.perf_counter() - start
    stderr = err.getvalue() + "".join(fd_err)
    stdout = out.getvalue() + "".join(fd_out)
    return CliResult(argv, code, stdout, stderr, exc, tb, seconds)


def call_api(
    fn: Callable[[], Any], limit: float = EXAMPLE_LIMIT
) -> tuple[Any, BaseException | None]:
    """(return value, None) or (None, the exception), with bounded time and memory."""
    import warnings

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            with memory_guard(), time_limit(limit):
                return fn(), None
    except BaseException as exc:
        if isinstance(exc, KeyboardInterrupt):
            raise
        return None, exc


def where(exc: BaseException) -> str:
    frames = traceback.extract_tb(exc.__traceback__)
    ours = [f for f in frames if "/ndob/" in f.filename.replace(os.sep, "/")]
    f = ours[-1] if ours else (frames[-1] if frames else None)
    return f" at {Path(f.filename).name}:{f.lineno} in {f.name}" if f else ""


# --------------------------------------------------------------------------- messages


def _variants(name: str) -> list[str]:
    name = name.strip()
    out = {name, name.replace("_", " ")}
    return [v for v in out if v]


def mentions(message: str, name: str) -> bool:
    """`name` (or it with spaces for underscores) appears in `message` as a whole word."""
    for v in _variants(name):
        pattern = r"(?<![A-Za-z0-9_])" + re.escape(v) + r"(?![A-Za-z0-9_])"
        if re.search(pattern, message, flags=re.IGNORECASE):
            return True
    return False


def names_file(message: str, file: Path) -> bool:
    return str(file) in message or file.name in message


def one_line_problems(res: CliResult) -> list[str]:
    """Exit 2 and exactly one stderr line starting `ndob: error:`, besides compile notices
    (argparse's usage error,
    exit 2 through SystemExit with `usage:` then one `error:` line, is accepted too: the
    existing tests expect it)."""
    problems = []
    if res.exc is not None:
        problems.append(f"exception escaped main: {res.exception_summary()}")
        return problems
    if res.code != 2:
        problems.append(f"exit status {res.code}, expected 2")
    # A loop compiled before the error was found announces itself first (one line each,
    # `ndob.engine.precompile.announce`): a notice of work done, not part of the error.
    lines = [line for line in res.lines if not line.startswith("ndob: compiling ")]
    argparse_usage = len(lines) >= 2 and lines[0].startswith("usage:") and ": error: " in lines[-1]
    if not argparse_usage and (len(lines) != 1 or not lines[0].startswith("ndob: error:")):
        problems.append(f"stderr is not one 'ndob: error:' line: {res.stderr.strip()[:400]!r}")
    return problems


def message(res: CliResult) -> str:
    lines = res.lines
    return lines[-1] if lines else ""


# --------------------------------------------------------------------------- outputs


def snapshot(root: Path, skip: Path | None = None) -> set[str]:
    """Every file and folder below `root` (relative), minus those inside `skip`."""
    found = set()
    for dirpath, dirnames, filenames in os.walk(root):
        here = Path(dirpath)
        if skip is not None and (here == skip or skip in here.parents):
            dirnames[:] = []
            continue
        for name in [*dirnames, *filenames]:
            p = here / name
            if skip is not None and p == skip:
                continue
            found.add(str(p.relative_to(root)))
    return found


_PIPE = re.compile(r"(?<!\\)\|")


def report_table_problems(report: str, n_cases: int) -> list[str]:
    """The metrics tables of report.md: every row with the header's number of cells, and
    the first (steady-state) table with one row per case."""
    problems = []
    groups: list[list[str]] = []
    current: list[str] = []
    for line in report.splitlines():
        if line.startswith("|"):
            current.append(line)
        elif current:
            groups.append(current)
            current = []
    if current:
        groups.append(current)
    if not groups:
        return ["report.md has no metrics table"]
    for g in groups:
        cells = {len(_PIPE.findall(line)) for line in g}
        if len(cells) != 1:
            problems.append(f"a report table has rows with different cell counts: {g[:4]!r}")
            break
    if len(groups[0]) != n_cases + 2:
        problems.append(f"the steady-state table has {len(groups[0]) - 2} rows for {n_cases} cases")
    return problems


def run_output_problems(out: Path, case_names: Sequence[str] | None) -> list[str]:
    """What a successful `ndob run` must leave in `out`."""
    problems = []
    for name in ("report.md", "metrics.json", "fig2_joint_positions.png"):
        if not (out / name).is_file():
            problems.append(f"exit 0 but {name} is missing")
    if not (out / "timeseries").is_dir():
        problems.append("exit 0 but timeseries/ is missing")
    if problems:
        return problems
    try:
        metrics = json.loads((out / "metrics.json").read_text())
    except ValueError as exc:
        return [f"metrics.json is not JSON ({exc})"]
    report = (out / "report.md").read_text(errors="replace")
    diverged = [k for k, m in metrics.get("cases", {}).items() if m.get("diverged")]
    if diverged and "diverged" not in report.lower():
        problems.append(f"cases {diverged} diverged but report.md does not say so")
    if case_names is not None:
        missing = [c for c in case_names if not (out / "timeseries" / f"{c}.csv").is_file()]
        if missing:
            problems.append(f"timeseries/ lacks the CSV of cases {missing}")
    problems += report_table_problems(report, len(metrics.get("cases", {})))
    return problems


def sweep_output_problems(out: Path) -> list[str]:
    problems = []
    for name in ("results.parquet", "summary.json", "sweep.json"):
        if not (out / name).is_file():
            problems.append(f"exit 0 but {name} is missing")
    if not (out / "figures").is_dir():
        problems.append("exit 0 but figures/ is missing")
    return problems


def compare_output_problems(out: Path) -> list[str]:
    """What a successful `ndob compare` must leave in `out`."""
    problems = []
    for name in ("results.parquet", "summary.parquet", "compare.md", "sweep.json"):
        if not (out / name).is_file():
            problems.append(f"exit 0 but {name} is missing")
    if not (out / "figures").is_dir():
        problems.append("exit 0 but figures/ is missing")
    return problems


# --------------------------------------------------------------------------- one scenario run


@dataclass
class Expect:
    """What a generated scenario must do.

    - `names`: the refusal must mention one of these (the mutated key or an alias); empty:
      the file alone (unparseable text);
    - `must_refuse`: definitely invalid, so "ran" is a failure ("accepted although invalid");
    - `must_run`: definitely valid (documented), so a refusal is a failure;
    - `not_words`: words the refusal must not use (e.g. "does not exist" for a directory).
    """

    description: str
    names: tuple[str, ...] = ()
    must_refuse: bool = False
    must_run: bool = False
    not_words: tuple[str, ...] = ()
    need_words: tuple[str, ...] = ()
    file_named: bool = True


@dataclass
class Outcome:
    outcome: str
    problems: list[str]
    result: CliResult
    out: Path
    root: Path
    extra: dict[str, Any] = field(default_factory=dict)


def example_root(base: Path) -> Path:
    base.mkdir(parents=True, exist_ok=True)
    return Path(tempfile.mkdtemp(prefix="ex-", dir=base))


ROOT_TOKEN = "@ROOT@"


def run_scenario_text(
    suite: str,
    text: str | bytes,
    expect: Expect,
    base: Path,
    command: str = "run",
    extra_args: Sequence[str] = (),
    case_names: Sequence[str] | None = None,
    limit: float = EXAMPLE_LIMIT,
    keep: bool = False,
    strict: bool = False,
) -> Outcome:
    """Write `text` as root/scen/s.toml, run `ndob COMMAND` on it with --out root/run/out
    (cwd root/cwd), classify, count and (unless collecting) raise on failure.

    `strict` (the defect tests): always raise on a problem, and count nothing."""
    root = example_root(base)
    if isinstance(text, str):
        text = text.replace(ROOT_TOKEN, str(root))
        data = text.encode("utf-8", "surrogatepass")
    else:
        data = text.replace(ROOT_TOKEN.encode(), str(root).encode())
    scen, run, cwd = root / "scen", root / "run", root / "cwd"
    for d in (scen, run, cwd):
        d.mkdir()
    file = scen / "s.toml"
    file.write_bytes(data)
    out = run / "out"
    before = snapshot(root)
    with contextlib.chdir(cwd):
        res = call_main([command, str(file), "--out", str(out), "--quiet", *extra_args], limit)
    outside = sorted(snapshot(root, skip=out) - before)
    problems: list[str] = []
    if outside:
        problems.append(f"wrote outside --out: {outside[:5]}")
    if res.exc is not None and isinstance(res.exc, Hang):
        problems.append(f"hang: {res.exc}")
        outcome = "failed"
    elif res.exc is None and res.code == 0:
        outcome = "ran"
        if expect.must_refuse:
            problems.append("accepted although invalid (exit 0)")
        checker = run_output_problems if command == "run" else None
        if checker is not None:
            problems += checker(out, case_names)
        elif command == "compare":
            problems += compare_output_problems(out)
        else:
            problems += sweep_output_problems(out)
    else:
        outcome = "refused"
        problems += one_line_problems(res)
        msg = message(res)
        if not problems:
            if expect.must_run:
                problems.append("refused although valid")
            if expect.names and not any(mentions(msg, n) for n in expect.names):
                problems.append(f"the message does not name {' or '.join(map(repr, expect.names))}")
            if expect.file_named and not names_file(msg, file):
                problems.append("the message does not name the scenario file")
            for word in expect.not_words:
                if word.lower() in msg.lower():
                    problems.append(f"the message says {word!r}")
            if expect.need_words and not any(w.lower() in msg.lower() for w in expect.need_words):
                problems.append(
                    f"the message does not say {' or '.join(map(repr, expect.need_words))}"
                )
    if problems:
        outcome = "failed"
    identity = data.decode("utf-8", "replace") + "\0" + command + " ".join(extra_args)
    if VERBOSE:
        print(
            f"[{suite}] {outcome:8} {res.seconds:6.2f} s  {expect.description[:150]}",
            file=sys.__stderr__,
        )
    if not strict:
        record(suite, outcome, identity, res.seconds)
    result = Outcome(outcome, problems, res, out, root)
    if problems:
        fail(suite, expect.description, problems, "  " + res.brief(), strict=strict)
    elif not keep:
        shutil.rmtree(root, ignore_errors=True)
    return result


# --------------------------------------------------------------------------- key kinds

Kind = str | tuple[str, tuple[str, ...]]

SIMULATION_KEYS: dict[str, Kind] = {
    "duration": "duration",
    "control_period": "control_period",
    "plant_step": "plant_step",
    "integrator": ("enum", ("rk4", "solve_ivp")),
    "mode": ("enum", ("sampled", "continuous")),
    "path": ("enum", ("python",)),  # auto/compiled would compile numba kernels (tens of s)
    "state_bound": "pos",
    "torque_limit": "tlimit",
    "observer_torque": ("enum", ("applied", "commanded")),
}
NOISE_KEYS: dict[str, Kind] = {
    "position_std": "nonneg_vec",
    "velocity_std": "nonneg_vec",
    "seed": "seed",
}
ROBOT_KEYS: dict[str, Kind] = {
    "model": "model",
    "urdf": "file",
    "mjcf": "file",
    "tool_frame": "maybe_text",
    "backend": ("enum", ()),
    "payload_mass": "nonneg",
    "mass_scale": "pos_vec",
    "inertia_scale": "pos_vec",
    "friction": ("enum", ("ndob", "mujoco")),
    "timestep": "nonneg",
}
CONTROLLER_KEYS: dict[str, Kind] = {
    **ROBOT_KEYS,
    "law": ("enum", ("computed_torque", "pd_gravity")),
    "kp": "gain",
    "kv": "gain",
}
SCENARIO_KEYS: dict[str, Kind] = {"name": "name", "description": "text"}
REFERENCE_KEYS: dict[str, dict[str, Kind]] = {
    "square": {"kind": "kind", "amplitude": "vec_req", "period": "pos_vec", "offset": "vec"},
    "step": {"kind": "kind", "initial": "vec", "final": "vec_req", "time": "vec"},
    "sinusoid": {
        "kind": "kind",
        "amplitude": "vec_req",
        "frequency": "vec",
        "phase": "vec",
        "offset": "vec",
    },
    "quintic": {
        "kind": "kind",
        "start": "vec",
        "goal": "vec_req",
        "t_start": "real",
        "duration": "pos",
    },
}
DISTURBANCE_KEYS: dict[str, dict[str, Kind]] = {
    "stribeck": {
        "kind": "kind",
        "coulomb": "nonneg_vec",
        "static": "nonneg_vec",
        "viscous": "nonneg_vec",
        "stribeck_velocity": "pos_vec",
        "smooth_epsilon": "nonneg",
        "stick_window": "nonneg",
        "stick_time": "nonneg",
    },
    "lugre": {
        "kind": "kind",
        "bristle_stiffness": "nonneg_vec",
        "bristle_damping": "nonneg_vec",
        "viscous": "nonneg_vec",
        "coulomb": "pos_vec",
        "static": "pos_vec",
        "stribeck_velocity": "pos_vec",
    },
    "dahl": {
        "kind": "kind",
        "bristle_stiffness": "nonneg_vec",
        "coulomb": "pos_vec",
        "viscous": "nonneg_vec",
    },
    "payload": {"kind": "kind", "weights": "weights", "switch_times": "switch_times"},
    "wrench": {"kind": "kind", "times": "wrench_times", "wrenches": "wrenches"},
    "constant": {"kind": "kind", "value": "vec"},
    "step": {"kind": "kind", "time": "real", "before": "vec", "after": "vec"},
    "sinusoid": {
        "kind": "kind",
        "amplitude": "vec",
        "frequency": "vec",
        "phase": "vec",
        "offset": "vec",
    },
}
CASE_KEYS: dict[str, Kind] = {
    "observer": "observer",
    "label": "text",
    "alpha": "pos",
    "gamma": "pos",
    "coupling_sign": ("enum", ("corrected", "printed")),
    "discretization": ("enum", ("euler", "implicit")),
    "gain": "gain",
    "kp": "case_gain",
    "kv": "case_gain",
}
REQUIRED = {
    ("reference", "square"): ("amplitude", "period"),
    ("reference", "step"): ("final", "time"),
    ("reference", "sinusoid"): ("amplitude", "frequency"),
    ("reference", "quintic"): ("start", "goal", "duration"),
    ("disturbance", "stribeck"): ("coulomb", "static", "viscous", "stribeck_velocity"),
    ("disturbance", "payload"): ("weights",),
    ("disturbance", "lugre"): (),
    ("disturbance", "dahl"): (),
    ("disturbance", "wrench"): ("times", "wrenches"),
    ("disturbance", "constant"): ("value",),
    ("disturbance", "step"): ("time", "before", "after"),
    ("disturbance", "sinusoid"): ("amplitude", "frequency"),
}
#: Keys whose message may use another spelling (from the docstrings).
ALIASES = {"kp": ("K_p",), "kv": ("K_v",), "gamma": ("γ",), "alpha": ("α",)}

SCALAR_KINDS = {"pos", "nonneg", "real", "duration", "seed", "plant_step", "control_period"}
VECTOR_KINDS = {"vec", "vec_req", "pos_vec", "nonneg_vec", "gain", "case_gain", "tlimit"}
LIST_KINDS = {"weights", "switch_times", "wrench_times", "wrenches"}
NUMERIC_KINDS = SCALAR_KINDS | VECTOR_KINDS | LIST_KINDS
TEXT_KINDS = {"model", "file", "name", "text", "maybe_text", "kind", "observer", "enum"}
POSITIVE_KINDS = {
    "pos",
    "duration",
    "plant_step",
    "control_period",
    "pos_vec",
    "gain",
    "case_gain",
    "tlimit",
}
NONNEG_KINDS = POSITIVE_KINDS | {"nonneg", "nonneg_vec", "seed", "switch_times", "wrench_times"}

BAD_NAMES = (
    "../../x",
    "../x",
    "@ROOT@/abs_name",
    "a/b",
    "x\x00y",
    "",
    " ",
    "..",
    ".",
    "a\\b",
    "dob/../../y",
    "\n",
    "x\ty",
)
ODD_NAMES = ("a-b", "1x", "a.b", "ünï", "A" * 80)


def kind_name(kind: Kind) -> str:
    return kind if isinstance(kind, str) else kind[0]


def is_bad_name(name: str) -> bool:
    """A name no plain identifier can be: separators, NUL, whitespace, dots only, empty."""
    return (
        not name
        or name in (".", "..")
        or any(c in name for c in "/\\\0")
        or any(c.isspace() for c in name)
        or "@ROOT@" in name
    )


def vector(n: int, value: float) -> list[float]:
    return [value] * n


def matrix(n: int, diag: float, off: float = 0.0) -> list[list[float]]:
    return [[diag if i == j else off for j in range(n)] for i in range(n)]


def _is_paper(doc: dict[str, Any]) -> bool:
    return (
        doc.get("plant", {}).get("model") == "scara"
        and doc.get("plant", {}).get("backend") == "ndob"
    )


def valid_alternatives(key: str, kind: Kind, n: int, doc: dict[str, Any]) -> list[Any]:
    """Values of `key` that are certainly valid (documented), for `must_run` examples."""
    k = kind_name(kind)
    if k == "enum":
        options = list(kind[1])  # type: ignore[index]
        if not _is_paper(doc):
            # solve_ivp on a Pinocchio arm with sgn() friction crawls (minutes for 0.05 s):
            # slow, not wrong, so left out of the "must run" values.
            options = [o for o in options if o not in ("continuous", "solve_ivp")]
        return options
    sim = doc.get("simulation", {})
    table = {
        "duration": [0.03, 0.02],
        "control_period": [2 * sim.get("plant_step", 2.5e-4)]
        if sim.get("duration", SHORT) >= 0.01
        else [],
        "plant_step": [sim.get("control_period", 1e-3) / 2],
        "state_bound": [1e3, 1e6],
        "torque_limit": [50.0, vector(n, 80.0)],
        "position_std": [1e-4, vector(n, 1e-4)],
        "velocity_std": [1e-3, vector(n, 1e-3)],
        "seed": [7, 123456],
        "payload_mass": [1.0],
        "mass_scale": [1.1, vector(n, 0.9)],
        "inertia_scale": [1.1, vector(n, 0.9)],
        "timestep": [0.0],
        "kp": [25.0, vector(n, 20.0), matrix(n, 16.0)],
        "kv": [8.0, vector(n, 7.0), matrix(n, 6.0)],
        "gain": [5.0, vector(n, 8.0)],
        "alpha": [5.0, 2.0],
        "gamma": [2.0, 5.0],
        "amplitude": [vector(n, 0.2)],
        "period": [4.0, vector(n, 4.0)],
        "offset": [0.1, vector(n, -0.1)],
        "initial": [0.0, vector(n, 0.05)],
        "final": [vector(n, 0.1)],
        "time": [0.02],
        "frequency": [2.0, vector(n, 1.0)],
        "phase": [0.5, vector(n, 0.1)],
        "start": [0.0, vector(n, 0.05)],
        "goal": [vector(n, 0.2)],
        "t_start": [0.01],
        "coulomb": [0.2, vector(n, 0.3)],
        "static": [0.4, vector(n, 0.5)],
        "viscous": [0.1, vector(n, 0.05)],
        "stribeck_velocity": [0.1, vector(n, 0.05)],
        "smooth_epsilon": [0.01],
        "stick_window": [0.0, 1e-3],
        "stick_time": [0.0, 0.01],
        "bristle_stiffness": [1e4, vector(n, 2e4)],
        "bristle_damping": [10.0, vector(n, 5.0)],
        "weights": [[0.0, 5.0], [10.0, 0.0], [3.0, 3.0]],
        "switch_times": [[0.02]],
        "value": [vector(n, 0.1)],
        "before": [vector(n, 0.0)],
        "after": [vector(n, 0.3)],
    }
    if k == "case_gain" and key in ("kp", "kv"):
        return [25.0 if key == "kp" else 8.0, [], *table[key][1:]]
    if k == "model":
        return (
            ["scara_pinocchio"] if n == 4 and doc.get("plant", {}).get("model") == "scara" else []
        )
    if k in ("text",):
        return [
            "a label",
            "x | y",
            "**bold** _it_ `code` <b>",
            "line\nbreak",
            "ünïcødé ✓",
            "#" * 300,
        ]
    return list(table.get(key, []))


@dataclass(frozen=True)
class Mutation:
    """One change to a scenario dict: set (or delete, `value is DELETE`) `path`."""

    path: tuple[Any, ...]
    value: Any
    category: str
    names: tuple[str, ...]
    must_refuse: bool = False
    must_run: bool = False
    need_words: tuple[str, ...] = ()

    def describe(self) -> str:
        where = ".".join(str(p) for p in self.path)
        if self.value is DELETE:
            return f"delete {where} ({self.category})"
        text = repr(self.value)
        if len(text) > 160:
            text = text[:150] + "...]"
        return f"{where} = {text} ({self.category})"

    def expect(self, base: str) -> Expect:
        return Expect(
            f"[{base}] {self.describe()}",
            names=self.names,
            must_refuse=self.must_refuse,
            must_run=self.must_run,
            need_words=self.need_words,
        )


class _Delete:
    def __repr__(self) -> str:
        return "<delete>"


DELETE = _Delete()


def apply(doc: dict[str, Any], mutation: Mutation) -> dict[str, Any]:
    """A mutated copy of `doc` (the path's containers are created when missing)."""
    out = copy.deepcopy(doc)
    target: Any = out
    for part in mutation.path[:-1]:
        if isinstance(target, dict):
            target = target.setdefault(part, {})
        else:
            target = target[part]
    last = mutation.path[-1]
    if mutation.value is DELETE:
        if isinstance(target, dict):
            target.pop(last, None)
        else:
            del target[last]
    else:
        target[last] = mutation.value
    return out


def rename_case(doc: dict[str, Any], old: str, new: str) -> dict[str, Any]:
    out = copy.deepcopy(doc)
    out["cases"] = {(new if k == old else k): v for k, v in out["cases"].items()}
    return out


# --------------------------------------------------------------------------- bad values

from hypothesis import strategies as st  # noqa: E402

NUMERIC_CATEGORIES = (
    "string",
    "numstring",
    "bool",
    "table",
    "nonfinite",
    "negative",
    "zero",
    "huge",
    "tiny",
    "empty",
    "ragged",
    "deep",
    "valid",
)
SCALAR_ONLY = ("list_for_scalar",)
VECTOR_ONLY = (
    "nonfinite_elem",
    "string_elem",
    "bool_elem",
    "short",
    "long",
    "matrix",
    "nonsym",
    "scalar",
)
LIST_ONLY = ("nonfinite_elem", "string_elem", "short", "long", "scalar", "nested")
TEXT_CATEGORIES = ("number", "bool", "list", "table", "text", "valid", "nul")

TEXT = st.text(
    alphabet=st.characters(blacklist_categories=("Cs",), max_codepoint=0x2FFF),
    min_size=0,
    max_size=24,
)


def categories(kind: Kind) -> tuple[str, ...]:
    k = kind_name(kind)
    if k in SCALAR_KINDS:
        return NUMERIC_CATEGORIES + SCALAR_ONLY
    if k in VECTOR_KINDS:
        return NUMERIC_CATEGORIES + VECTOR_ONLY
    if k in LIST_KINDS:
        return NUMERIC_CATEGORIES + LIST_ONLY
    return TEXT_CATEGORIES


def _default_element(key: str, kind: str) -> float:
    if kind in ("gain", "case_gain"):
        return 16.0
    if kind == "tlimit":
        return 50.0
    if kind in ("pos_vec",):
        return 0.1 if key == "stribeck_velocity" else 1.0
    return 0.1


def _list_base(key: str, kind: str, n: int, current: Any) -> list[Any]:
    """A valid-looking list for the key, to break one element of."""
    if isinstance(current, list) and current and all(isinstance(v, int | float) for v in current):
        return list(current)
    if kind == "wrenches":
        return [[0.0, 0.0, -1.0], [0.0, 0.0, -2.0]]
    if kind in ("weights",):
        return [10.0, 5.0]
    if kind == "switch_times":
        return [0.02]
    if kind == "wrench_times":
        return [0.0, 0.02]
    return vector(n, _default_element(key, kind))


@st.composite
def bad_value(
    draw: Any, key: str, kind: Kind, n: int, doc: dict[str, Any], current: Any = None
) -> tuple[Any, str, bool, bool, tuple[str, ...]]:
    """(value, category, must_refuse, must_run, names) of one mutation of `key`."""
    k = kind_name(kind)
    names = (key, *ALIASES.get(key, ()))
    cats = list(categories(kind))
    alternatives = valid_alternatives(key, kind, n, doc)
    if not alternatives:
        cats.remove("valid")
    cat = draw(st.sampled_from(cats))
    refuse = run = False
    if k in NUMERIC_KINDS:
        if cat == "string":
            value: Any = draw(st.sampled_from(["abc", "", " ", "x1"]))
            refuse = True
        elif cat == "numstring":
            value = draw(st.sampled_from(["1.0", "0.5", "16", "nan", "1e3"]))
            refuse = True
        elif cat == "bool":
            value, refuse = draw(st.booleans()), True
        elif cat == "table":
            value, refuse = draw(st.sampled_from([{}, {"value": 1.0}, {"a": [1.0]}])), True
        elif cat == "nonfinite":
            value, refuse = draw(st.sampled_from([math.nan, math.inf, -math.inf])), True
        elif cat == "negative":
            value = draw(st.sampled_from([-1.0, -1e-3, -1e300, -1]))
            if k in LIST_KINDS:
                base = _list_base(key, k, n, current)
                value = [
                    ([value] * len(base[0])) if isinstance(base[0], list) else value for _ in base
                ]
                refuse = k in ("switch_times", "wrench_times")
            else:
                refuse = k in NONNEG_KINDS
        elif cat == "zero":
            value = draw(st.sampled_from([0.0, 0]))
            refuse = k in POSITIVE_KINDS
            run = k in ("nonneg", "nonneg_vec", "seed") and key != "timestep"
            if k == "seed":
                value = 0
        elif cat == "huge":
            value = draw(st.sampled_from([1e300, 1e20]))
            refuse = k in ("duration", "control_period", "plant_step") or (
                k == "seed" and isinstance(value, float)
            )
        elif cat == "tiny":
            value = draw(st.sampled_from([1e-12, 1e-9, 5e-324]))
            refuse = k in ("duration", "control_period", "plant_step", "seed")
        elif cat == "empty":
            value = []
            refuse = k not in ("tlimit", "case_gain", "switch_times")
            run = k in ("tlimit", "case_gain")
        elif cat == "list_for_scalar":
            value, refuse = draw(st.sampled_from([[1.0, 2.0], [1.0], [[1.0]]])), True
        elif cat == "ragged":
            value, refuse = (
                draw(
                    st.sampled_from([[[1.0, 2.0], [3.0]], [1.0, [2.0, 3.0]], [[1.0], 2.0, [[3.0]]]])
                ),
                True,
            )
        elif cat == "deep":
            depth = draw(st.sampled_from([3, 20, 600, 5000]))
            value, refuse = Deep(depth, 1.0), True
            if depth >= 400:
                names = ()  # tomllib itself cannot parse it: the file is all that can be named
        elif cat in ("nonfinite_elem", "string_elem", "bool_elem"):
            base = _list_base(key, k, n, current)
            i = draw(st.integers(0, len(base) - 1))
            bad = {
                "nonfinite_elem": draw(st.sampled_from([math.nan, math.inf, -math.inf])),
                "string_elem": draw(st.sampled_from(["abc", "1.0"])),
                "bool_elem": True,
            }[cat]
            if isinstance(base[i], list):
                row = list(base[i])
                row[0] = bad
                base[i] = row
            else:
                base[i] = bad
            value, refuse = base, True
        elif cat in ("short", "long"):
            base = _list_base(key, k, n, current)
            if cat == "short":
                value = base[:-1] if len(base) > 1 else []
            else:
                value = [*base, base[-1]]
            refuse = True
            if k == "wrenches" and cat == "long":
                value = [*base[:-1], [*base[-1], 0.0]]  # a 4-vector: neither a force nor a wrench
            if k == "switch_times" and cat == "short":
                refuse = True  # two weights need one switch time
        elif cat == "matrix":
            value = matrix(n, _default_element(key, k))
            refuse = k not in ("gain", "case_gain")
            run = k in ("gain", "case_gain")
        elif cat == "nonsym":
            value = matrix(n, 16.0)
            value[0][1] = 5.0
            refuse = True
        elif cat == "scalar":
            value = _default_element(key, k) if k != "case_gain" else (25.0 if key == "kp" else 8.0)
            # One switch time written as a number may fairly be read as a list of one.
            refuse = k in LIST_KINDS and k != "switch_times"
            run = k in ("tlimit", "case_gain", "gain", "pos_vec", "nonneg_vec")
        elif cat == "nested":
            value, refuse = [_list_base(key, k, n, current)], True
            if k == "wrenches":
                value = [[v] for v in _list_base(key, k, n, current)]
        else:  # valid
            value, run = draw(st.sampled_from(alternatives)), True
    else:
        options = kind[1] if isinstance(kind, tuple) else ()
        if cat == "number":
            value, refuse = draw(st.sampled_from([5, 1.5, -1, math.nan])), True
        elif cat == "bool":
            value, refuse = draw(st.booleans()), True
        elif cat == "list":
            value, refuse = draw(st.sampled_from([["a"], [], [1.0]])), True
        elif cat == "table":
            value, refuse = {"x": "y"}, True
        elif cat == "nul":
            value = "sc\x00ara" if k != "text" else "nul \x00 byte"
            refuse = k != "text"  # free text with a NUL byte: either answer is fair
        elif cat == "valid":
            value, run = draw(st.sampled_from(alternatives)), True
        else:  # text
            if k == "name":
                value = draw(st.one_of(st.sampled_from(BAD_NAMES + ODD_NAMES), TEXT))
            else:
                value = draw(
                    st.one_of(
                        TEXT,
                        st.sampled_from(["", "scara ", "SCARA", "../../etc/passwd", "x" * 3000]),
                    )
                )
            if k in ("enum", "kind", "observer"):
                refuse = value not in options
            elif k == "model":
                from ndob.models import available

                refuse = value not in available()
            elif k == "file":
                refuse = value != ""
            elif k == "name":
                refuse = is_bad_name(value)
                if refuse:
                    names = (*names, "identifier")
            elif k == "text":
                run = True
    return value, cat, refuse, run, names


# --------------------------------------------------------------------------- scenario mutations


def reference_variant(kind: str, n: int) -> dict[str, Any]:
    """A valid [reference] of `kind` for n joints."""
    return {
        "square": {"kind": "square", "amplitude": vector(n, 0.2), "period": 10.0, "offset": 0.0},
        "step": {"kind": "step", "initial": 0.0, "final": vector(n, 0.1), "time": 0.01},
        "sinusoid": {
            "kind": "sinusoid",
            "amplitude": vector(n, 0.1),
            "frequency": 2.0,
            "phase": 0.0,
            "offset": 0.0,
        },
        "quintic": {
            "kind": "quintic",
            "start": 0.0,
            "goal": vector(n, 0.1),
            "t_start": 0.0,
            "duration": 0.04,
        },
    }[kind]


def disturbance_variant(kind: str, n: int) -> dict[str, Any]:
    """A valid [[disturbance]] term of `kind` for n joints."""
    return {
        "wrench": {
            "kind": "wrench",
            "times": [0.0, 0.02],
            "wrenches": [[0.0, 0.0, -5.0], [0.0, 0.0, -2.0, 0.0, 0.0, 0.0]],
        },
        "constant": {"kind": "constant", "value": vector(n, 0.1)},
        "lugre": {
            "kind": "lugre",
            "bristle_stiffness": 1e4,
            "bristle_damping": 10.0,
            "coulomb": vector(n, 0.3),
            "static": vector(n, 0.5),
            "stribeck_velocity": 0.05,
        },
        "dahl": {"kind": "dahl", "bristle_stiffness": 1e4, "coulomb": 0.3},
        "step": {"kind": "step", "time": 0.02, "before": 0.0, "after": vector(n, 0.2)},
        "sinusoid": {
            "kind": "sinusoid",
            "amplitude": vector(n, 0.1),
            "frequency": 5.0,
            "phase": 0.0,
            "offset": 0.0,
        },
    }[kind]


CASE_VARIANTS = {
    "accel": {"observer": "acceleration", "label": "acceleration observer", "gain": 10.0},
    "momentum": {"observer": "momentum", "label": "momentum observer", "gain": 10.0},
    "implicit": {
        "observer": "paper",
        "label": "implicit",
        "alpha": 10.0,
        "gamma": 2.0,
        "discretization": "implicit",
    },
}

GROUPS = (
    "simulation",
    "noise",
    "plant",
    "controller",
    "reference",
    "disturbance",
    "cases",
    "structure",
    "names",
)


def _section_targets(
    doc: dict[str, Any], section: str, keys: dict[str, Kind]
) -> list[tuple[tuple[Any, ...], str, Kind]]:
    return [((section, key), key, kind) for key, kind in keys.items()]


def targets(doc: dict[str, Any], group: str) -> list[tuple[tuple[Any, ...], str, Kind]]:
    """(path, key, kind) of every key the group mutates."""
    if group == "simulation":
        return _section_targets(doc, "simulation", SIMULATION_KEYS)
    if group == "noise":
        return _section_targets(doc, "noise", NOISE_KEYS)
    if group == "plant":
        return _section_targets(doc, "plant", ROBOT_KEYS)
    if group == "controller":
        return _section_targets(doc, "controller", CONTROLLER_KEYS)
    if group == "reference":
        return _section_targets(doc, "reference", REFERENCE_KEYS[doc["reference"]["kind"]])
    if group == "disturbance":
        out = []
        for i, term in enumerate(doc.get("disturbance", [])):
            out += [
                (("disturbance", i, key), key, kind)
                for key, kind in DISTURBANCE_KEYS[term["kind"]].items()
            ]
        return out
    if group == "cases":
        out = []
        for name, case in doc["cases"].items():
            observer = case.get("observer", "paper")
            allowed = {"observer", "label", "kp", "kv"} | {
                "none": set(),
                "paper": {"alpha", "gamma", "coupling_sign", "discretization"},
                "acceleration": {"gain"},
                "momentum": {"gain"},
            }[observer]
            out += [
                (("cases", name, key), key, kind)
                for key, kind in CASE_KEYS.items()
                if key in allowed
            ]
        return out
    if group == "structure":
        return _section_targets(doc, "scenario", SCENARIO_KEYS)
    raise ValueError(group)


@st.composite
def scenario_doc(draw: Any, group: str) -> tuple[str, dict[str, Any]]:
    """A valid base scenario for the group: a bundled one, perhaps with another reference
    kind, an extra disturbance term or an extra observer case."""
    base = draw(
        st.sampled_from(
            ["paper_scara"] * 6
            + ["panda_payload", "puma560_payload", "stanford_payload", "scara_mujoco"]
        )
    )
    doc = base_doc(base)
    n = joints(doc)
    label = base
    if group == "reference":
        kind = draw(st.sampled_from(["square", "step", "sinusoid", "quintic"]))
        if kind != doc["reference"]["kind"]:
            doc["reference"] = reference_variant(kind, n)
            label += f"+{kind} reference"
    if group == "disturbance":
        extra = draw(
            st.sampled_from([None, "wrench", "constant", "step", "sinusoid", "lugre", "dahl"])
        )
        if extra:
            doc["disturbance"].append(disturbance_variant(extra, n))
            label += f"+{extra} disturbance"
    if group == "cases":
        extra = draw(st.sampled_from([None, "accel", "momentum", "implicit"]))
        if extra:
            doc["cases"][extra] = copy.deepcopy(CASE_VARIANTS[extra])
            label += f"+{extra} case"
    return label, doc


def _get(doc: Any, path: Sequence[Any]) -> Any:
    for p in path:
        try:
            doc = doc[p]
        except (KeyError, IndexError, TypeError):
            return None
    return doc


@st.composite
def key_mutation(draw: Any, doc: dict[str, Any], group: str) -> Mutation:
    """A bad (or unusual) value for one key of the group."""
    path, key, kind = draw(st.sampled_from(targets(doc, group)))
    value, cat, refuse, run, names = draw(bad_value(key, kind, joints(doc), doc, _get(doc, path)))
    need = ("identifier",) if (kind == "name" and refuse and isinstance(value, str)) else ()
    # A change of observer that forces other keys is not generated (kind/observer: invalid only).
    return Mutation(tuple(path), value, cat, names, refuse, run, need)


UNKNOWN_KEYS = st.sampled_from(["bogus", "Duration", "kp2", "extra_key", "tau", "ñame"])


@st.composite
def structure_mutation(draw: Any, doc: dict[str, Any]) -> tuple[dict[str, Any], Mutation]:
    """Unknown keys and sections, sections of the wrong type, deleted keys, [scenario] keys."""
    what = draw(
        st.sampled_from(
            ["unknown_key", "unknown_section", "section_type", "delete", "scenario_key"]
        )
    )
    if what == "scenario_key":
        m = draw(key_mutation(doc, "structure"))
        return apply(doc, m), m
    if what == "unknown_key":
        tables: list[tuple[Any, ...]] = [
            ("scenario",),
            ("simulation",),
            ("noise",),
            ("plant",),
            ("controller",),
            ("reference",),
        ]
        tables += [("disturbance", i) for i in range(len(doc.get("disturbance", [])))]
        tables += [("cases", name) for name in doc["cases"]]
        table = draw(st.sampled_from(tables))
        key = draw(UNKNOWN_KEYS)
        value = draw(st.sampled_from([1.0, "x", [1.0], {"a": 1}]))
        m = Mutation((*table, key), value, "unknown key", (key,), True)
        return apply(doc, m), m
    if what == "unknown_section":
        name = draw(st.sampled_from(["simulations", "Noise", "extra", "case", "disturbances"]))
        value = draw(st.sampled_from([{"a": 1.0}, 3, "x", [{"kind": "constant"}]]))
        m = Mutation((name,), value, "unknown section", (name,), True)
        return apply(doc, m), m
    if what == "section_type":
        section = draw(
            st.sampled_from(
                [
                    "scenario",
                    "simulation",
                    "noise",
                    "plant",
                    "controller",
                    "reference",
                    "disturbance",
                    "cases",
                ]
            )
        )
        value = draw(
            st.sampled_from(
                [5, "text", [1.0, 2.0], [], True]
                + ([{"kind": "constant"}] if section == "disturbance" else [])
            )
        )
        if section == "disturbance" and value == []:
            m = Mutation((section,), value, "no disturbance", (section,), False, True)
        else:
            if section == "disturbance" and isinstance(value, dict):
                value = {"kind": "constant", "value": [0.1] * joints(doc)}
            m = Mutation((section,), value, "section of the wrong type", (section,), True)
        return apply(doc, m), m
    # delete a key or a whole optional section
    candidates: list[tuple[tuple[Any, ...], bool | None]] = []
    plant, ctrl = doc["plant"], doc["controller"]
    scara = plant.get("model") == ctrl.get("model") == "scara" and plant.get("backend") == "ndob"
    # Without [plant] or [controller] the default robot is the SCARA: harmless only on one.
    candidates += [(("noise",), False), (("plant",), False if scara else None)]
    candidates += [(("controller",), False if scara else None)]
    candidates += [(("disturbance",), False), (("cases",), False)]
    ref = doc["reference"]
    for key in ref:
        candidates.append(
            (("reference", key), key in REQUIRED[("reference", ref["kind"])] or key == "kind")
        )
    for i, term in enumerate(doc.get("disturbance", [])):
        for key in term:
            required = key in REQUIRED[("disturbance", term["kind"])] or key == "kind"
            if (
                term["kind"] == "payload"
                and key == "switch_times"
                and len(term.get("weights", [])) != 1
            ):
                required = None  # the default [] then disagrees with the weights: refused is fair
            candidates.append((("disturbance", i, key), required))
    for key in doc["simulation"]:
        if key not in ("duration", "path"):  # the defaults are a 20 s run and the compiled path
            candidates.append((("simulation", key), False))
    for name, case in doc["cases"].items():
        for key in case:
            if key != "observer":
                candidates.append((("cases", name, key), False))
    candidates.append((("reference",), True))
    path, required = draw(st.sampled_from(candidates))
    m = Mutation(path, DELETE, "deleted key", (str(path[-1]),), bool(required), required is False)
    return apply(doc, m), m


@st.composite
def name_mutation(draw: Any, doc: dict[str, Any]) -> tuple[dict[str, Any], Mutation]:
    """A case or scenario name that is not a plain identifier (or an odd but harmless one)."""
    name = draw(st.sampled_from(BAD_NAMES + ODD_NAMES + ("case_2", "Dob", "x" * 40)))
    bad = is_bad_name(name)
    plain = re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name) is not None
    where = draw(st.sampled_from(["rename", "add", "scenario"]))
    names = ("identifier",)
    if where == "scenario":
        m = Mutation(
            ("scenario", "name"),
            name,
            "scenario name",
            names,
            bad,
            plain,
            ("identifier",) if bad else (),
        )
        return apply(doc, m), m
    if where == "add":
        m = Mutation(
            ("cases", name),
            {"observer": "none", "label": "added"},
            "added case name",
            names,
            bad,
            plain and name not in doc["cases"],
            ("identifier",) if bad else (),
        )
        return apply(doc, m), m
    old = draw(st.sampled_from(list(doc["cases"])))
    m = Mutation(
        ("cases", old, "<renamed to>", name),
        None,
        "renamed case",
        names,
        bad,
        plain and name not in doc["cases"],
        ("identifier",) if bad else (),
    )
    return rename_case(doc, old, name), m


def case_names(doc: dict[str, Any]) -> list[str] | None:
    cases = doc.get("cases")
    if not isinstance(cases, dict):
        return None
    return list(cases) if cases else ["default"]
