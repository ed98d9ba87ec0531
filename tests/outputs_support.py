"""What the output tests (`test_issue16_outputs.py`, `test_fuzz_outputs.py`) share: the
shortest scenarios of `ndob run`, `ndob sweep` and `ndob compare`, links planted in an
output folder, and a victim outside it whose content and mtime must never change."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import fuzz_support as fz

#: `ndob compare` on the two-link arm: one case, two methods, one seed, 0.05 s, Python path.
COMPARE = """
[scenario]
name = "cmp"
[simulation]
duration = 0.05
control_period = 1e-3
plant_step = 5e-4
path = "python"
[noise]
position_std = 1e-5
velocity_std = 1e-3
seed = 4
[plant]
model = "planar2r"
[controller]
model = "planar2r"
law = "computed_torque"
kp = 100.0
kv = 20.0
[reference]
kind = "sinusoid"
amplitude = [0.3, 0.2]
frequency = [0.5, 0.7]
[cases.dob]
observer = "momentum"
[compare]
observers = ["none", "momentum"]
bandwidth = 25.0
noise_levels = [0.0]
seeds = SEEDS
settle = 0.01
chunk_size = 3
[compare.cases.quiet]
terms = []
"""


def run_text() -> str:
    """`ndob run`: the paper's SCARA, 0.05 s, one case without an observer."""
    doc = fz.base_doc("paper_scara")
    doc["cases"] = {"ctc": doc["cases"]["ctc"]}
    return fz.dumps(doc)


def sweep_doc() -> dict:
    """`ndob sweep`: the Monte Carlo scenario, 0.05 s, two samples of one case."""
    doc = fz.base_doc("scara_montecarlo")
    doc["sweep"].update(samples=2, chunk_size=2, keep_timeseries=[0], cases=["ctc"])
    return doc


def compare_text(seeds: object = 1) -> str:
    return COMPARE.replace("SEEDS", fz.toml_value(seeds))


def scenario_text(command: str) -> str:
    return {"run": run_text, "sweep": lambda: fz.dumps(sweep_doc()), "compare": compare_text}[
        command
    ]()


def argv(command: str, scenario: Path, out: Path) -> list[str]:
    extra = {"run": [], "sweep": ["--workers", "1"], "compare": ["--workers", "1", "--no-timing"]}
    return [command, str(scenario), "--out", str(out), "--quiet", *extra[command]]


#: Names each command writes below --out ("/" separates folders), links to plant there.
WRITTEN = {
    "run": (
        ".lock",
        "report.md",
        "report.html",
        "metrics.json",
        "fig2_joint_positions.png",
        "timeseries",
        "timeseries/ctc.csv",
    ),
    "sweep": (
        ".lock",
        "sweep.json",
        "summary.json",
        "results.parquet",
        "table",
        "figures",
        "timeseries",
        "timeseries/sample-00000",
        "timeseries/sample-00000/ctc.parquet",
    ),
    "compare": (".lock", "compare.md", "report.html", "summary.parquet", "figures", "table"),
}


@dataclass
class Victim:
    """A file and a folder outside --out, with what they held."""

    file: Path
    folder: Path

    @classmethod
    def make(cls, root: Path) -> Victim:
        file, folder = root / "victim.txt", root / "victim_dir"
        file.write_text("precious\n")
        folder.mkdir()
        (folder / "inside.txt").write_text("also precious\n")
        past = 1_600_000_000
        for p in (file, folder / "inside.txt", folder):
            os.utime(p, (past, past))
        return cls(file, folder)

    def state(self) -> tuple:
        files = sorted(self.folder.iterdir())
        return (
            self.file.read_bytes(),
            self.file.stat().st_mtime_ns,
            self.folder.stat().st_mtime_ns,
            [
                (p.name, p.read_bytes() if p.is_file() else None, p.stat().st_mtime_ns)
                for p in files
            ],
        )


def plant(out: Path, name: str, target: Path) -> Path:
    """A symbolic link `out/name` to `target` (its parent folders created as real ones)."""
    link = out / name
    link.parent.mkdir(parents=True, exist_ok=True)
    link.symlink_to(target)
    return link
