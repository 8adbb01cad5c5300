"""What the report passes down to the studies of the reproduction: the app's shipped files and engines.

:class:`ReportContext` is the :class:`pgr.studies.reproduction.study.Context` of ``pgr reproduce``: a study
asks it for a shipped scenario (:mod:`pgr.app.config.scenario`), a scenario's run, the example mission
(``examples/landfill_survey.toml``, or the copy shipped with pgr) parsed (:mod:`pgr.app.config.mission`) and
a mission's summary (:mod:`pgr.app.writers.summaries`). It holds nothing but the data folder, so that it
goes to a process pool with a study's jobs.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from pgr.app.config.mission import parse_mission
from pgr.app.config.scenario import Scenario, builtin_scenario_path, load_scenario, run_scenario
from pgr.app.writers.summaries import mission_summary
from pgr.library.simulation.result import ClosedLoopResult, SimulationResult
from pgr.studies.mission import Mission

__all__ = ["EXAMPLE_MISSION", "ReportContext"]

#: the example survey mission of the source tree (a wheel has the copy in pgr.app.config/missions)
EXAMPLE_MISSION = Path(__file__).resolve().parents[4] / "examples" / "landfill_survey.toml"


@dataclass(frozen=True)
class ReportContext:
    """The app's side of the reproduction; ``data_dir`` is the folder of the real datasets the user named
    (``None``: :func:`pgr.library.datasets.loaders.find_data_dir`'s default places)."""

    data_dir: Path | str | None = None

    def scenario(self, name: str) -> Scenario:
        """The shipped scenario ``name``, parsed."""
        return load_scenario(builtin_scenario_path(name))

    def run_scenario(self, scenario: Scenario) -> SimulationResult:
        """The run of ``scenario`` by the engine it names."""
        return run_scenario(scenario)

    def example_mission(self) -> str:
        """The TOML text of the example survey mission."""
        if EXAMPLE_MISSION.is_file():
            return EXAMPLE_MISSION.read_text()
        from importlib import resources

        return (resources.files("pgr.app.config") / "missions" / "landfill_survey.toml").read_text()

    def mission(self, table: dict, source: str) -> Mission:
        """A mission parsed and checked from its TOML ``table``."""
        return parse_mission(table, source)

    def mission_summary(self, mission: Mission, result: ClosedLoopResult, wall_seconds: float | None = None) -> dict:
        """The summary of a mission run (``summary.json`` of ``pgr mission``)."""
        return mission_summary(mission, result, wall_seconds)
