"""The report runs the studies of the reproduction (data) and draws their figures through the registry."""

import ast
import pickle
import re

import pytest

from pgr.app.plotting.registry import FIGURES, FILE_FIGURES, draw
from pgr.app.report import OUTPUTS, keep, report_text
from pgr.app.report.context import ReportContext
from pgr.library.errors import PgrError
from pgr.studies.reproduction import ch5_car
from pgr.studies.reproduction.study import Figure, Section, Study
from support import ROOT

STUDIES = ROOT / "src" / "pgr" / "studies" / "reproduction"


def _specs(cls: str) -> list[tuple[str, str]]:
    """(module, the name a spec of class ``cls`` gives) for every ``cls(file, "name", ...)`` in the studies."""
    found = []
    for p in sorted(STUDIES.glob("*.py")):
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, ast.Call) and getattr(node.func, "id", "") == cls and len(node.args) >= 2:
                name = node.args[1]
                assert isinstance(name, ast.Constant), f"{p.name}:{node.lineno}: name the {cls} function literally"
                found.append((p.name, name.value))
    return found


def test_every_figure_and_output_a_study_names_is_registered():
    figures = _specs("Figure")
    assert len(figures) >= 30  # the studies do name their figures
    unknown = [(m, n) for m, n in figures if n not in FIGURES and n not in FILE_FIGURES]
    assert not unknown, unknown
    outputs = _specs("Output")
    assert outputs and all(n in OUTPUTS for _, n in outputs), outputs


def test_a_figure_name_with_a_typo_is_refused_with_the_nearest(tmp_path):
    with pytest.raises(PgrError, match="figure 'trajectroy': .*did you mean 'trajectory'"):
        draw("trajectroy", tmp_path / "x.png")
    assert not (tmp_path / "x.png").exists()


def test_a_chapter_is_data_and_the_report_draws_it(tmp_path):
    """Chapters 4-5 in quick mode: the studies return their figures as specs (nothing written), every figure
    is linked in the text and every image the text links is a figure; the app draws them all."""
    sec = ch5_car.run(ReportContext(), quick=True)
    assert not any(tmp_path.iterdir())
    files = [f.file for f in sec.figures]
    assert files == ["figures/fig5-5.png"]
    assert set(re.findall(r"!\[[^]]*\]\(([^)]+)\)", sec.body)) == set(files)
    assert sec.rows[0].quantity == "Fig. 5.5: stop point P1 on S1 (mm)"
    (tmp_path / "figures").mkdir()
    keep(sec, tmp_path)
    png = (tmp_path / "figures" / "fig5-5.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 20000
    text = report_text([Section(sec.title, [Study(sec.body, sec.rows)], 1.25)], True, "OUT")
    assert "Regenerate with `pgr reproduce OUT`" in text and "(quick mode: smaller grids)" in text
    assert "| Fig. 5.5: stop point P1 on S1 (mm) | (-3834.5, 2399.9) |" in text
    assert text.index("## Chapters 4-5") < text.index("*(1.2 s)*")


def test_a_figure_spec_draws_what_its_function_draws(tmp_path):
    from pgr.app.plotting import save, trajectory_figure

    r = ReportContext().run_scenario(ReportContext().scenario("fig2-4"))
    spec = Figure("figures/a.png", "trajectory", (r, "Fig. 2.4"), {"kind": "unicycle"})
    (tmp_path / "figures").mkdir()
    keep(Section("t", [Study("", figures=[spec])]), tmp_path)
    save(trajectory_figure(r, "Fig. 2.4", kind="unicycle"), tmp_path / "b.png")
    assert (tmp_path / "figures" / "a.png").read_bytes() == (tmp_path / "b.png").read_bytes()


def test_the_context_goes_to_a_process_pool():
    """The seeds study of Section 1.1 sends the context with its jobs."""
    ctx = pickle.loads(pickle.dumps(ReportContext("some/data")))
    assert ctx == ReportContext("some/data")
    assert ctx.scenario("fig2-4").name == "fig2-4"
    assert "[mission]" in ctx.example_mission()
