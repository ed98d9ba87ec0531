"""The README's Python example, run as written (shorter runs, a smaller batch)."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

README = Path(__file__).resolve().parents[1] / "README.md"


def test_the_readme_python_example_runs() -> None:
    text = README.read_text(encoding="utf-8")
    block = text.split("```python\n", 1)[1].split("```", 1)[0]
    shorter = (
        block.replace("duration=20.0", "duration=2.0")
        .replace(
            "SimulationSettings(duration=10.0))] * 1000", "SimulationSettings(duration=1.0))] * 4"
        )
        .replace(
            "batch.rms_error.shape            # (1000, 4)", "assert batch.rms_error.shape == (4, 4)"
        )
    )
    assert shorter.count("duration=2.0") == 2 and "* 4" in shorter  # the example still has them
    names: dict[str, object] = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # check_theorem1 warns, as the example says
        exec(compile(shorter, str(README), "exec"), names)
    result = names["result"]
    assert result.metadata["path"] == "compiled"  # type: ignore[attr-defined]
    real = names["real"]
    assert [type(s).__name__ for s in real.sensing] == ["EncoderQuantisation", "VelocityEstimator"]  # type: ignore[attr-defined]
    realistic = names["realistic"]
    assert realistic.metadata["path"] == "compiled"  # type: ignore[attr-defined]
    assert not realistic.diverged  # type: ignore[attr-defined]
    assert np.abs(realistic.q - realistic.q_d).max() < 1.5  # type: ignore[attr-defined]  # the 1 rad steps
