"""docs/api.md runs: every python block, in order, in one namespace, in a folder holding
ssp/fig16.ssp built from this checkout."""
import re
from pathlib import Path

from dynplat_fmu.scenarios import scenarios
from dynplat_fmu.ssp.writer import pack_ssp

DOC = Path(__file__).resolve().parents[2] / "docs" / "api.md"


def python_blocks(text: str) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", text, re.S | re.M)


def test_every_python_block_of_the_api_doc_runs(built_fmus, tmp_path, monkeypatch, capsys):
    blocks = python_blocks(DOC.read_text())
    assert len(blocks) >= 6
    pack_ssp(scenarios()["fig16"], built_fmus["Platform"].parent, tmp_path / "ssp" / "fig16.ssp")
    monkeypatch.chdir(tmp_path)
    namespace = {}
    for number, block in enumerate(blocks, 1):
        exec(compile(block, f"{DOC.name} python block {number}", "exec"), namespace)
    out = capsys.readouterr().out
    assert "not a whole number" in out and "M_P" in out and "rows kept in None" in out  # the refusal and the failure were shown
    assert (tmp_path / "fig16.parquet").is_file() and (tmp_path / "fig16.parameters.json").is_file()
